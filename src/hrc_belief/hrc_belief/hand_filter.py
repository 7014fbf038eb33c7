"""Which hand points the tracker may use (pure: no rclpy, so it is tested without DDS).

A point is dropped, with the reason counted, when it is not finite, in another frame, stamped
too far in the past or future of the receiver's clock, not newer than the last accepted point
of that hand (out of order or duplicate), or outside the workspace box (and, box or not,
beyond `abs_limit` from the origin).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from hrc_common.checks import stamp_reason, workspace_box  # noqa: F401 (the tracker's box)

DROP_REASONS = ("non_finite", "wrong_frame", "stale_stamp", "future_stamp", "out_of_order",
                "outside_workspace")


@dataclass
class HandFilter:
    frame_id: str = "world"
    max_age_s: float = 1.0
    max_future_s: float = 0.5
    box_lo: tuple | None = None          # workspace box; None: not known yet
    box_hi: tuple | None = None
    abs_limit: float = 100.0             # m: always outside beyond this, box or not
    last_stamp: float | None = None
    accepted: int = 0
    dropped: dict = field(default_factory=lambda: {r: 0 for r in DROP_REASONS})

    def check(self, stamp: float, p, frame_id: str, now: float) -> str | None:
        """None if the point is usable (and then it counts as the newest), else the reason."""
        reason = self._reason(stamp, p, frame_id, now)
        if reason is None:
            self.last_stamp = stamp
            self.accepted += 1
        else:
            self.dropped[reason] += 1
        return reason

    def _reason(self, stamp: float, p, frame_id: str, now: float) -> str | None:
        if not (math.isfinite(stamp) and all(math.isfinite(float(c)) for c in p)):
            return "non_finite"
        if frame_id not in ("", self.frame_id):
            return "wrong_frame"
        reason = stamp_reason(stamp, now, self.max_age_s, self.max_future_s, self.last_stamp)
        if reason is not None:
            return reason
        if any(abs(float(c)) > self.abs_limit for c in p):
            return "outside_workspace"
        if self.box_lo is not None and not all(
                lo <= float(c) <= hi for c, lo, hi in zip(p, self.box_lo, self.box_hi)):
            return "outside_workspace"
        return None

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())
