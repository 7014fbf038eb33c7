"""Which hand points the tracker may use (pure: no rclpy, so it is tested without DDS).

A point is dropped, with the reason counted, when it is not finite, in another frame, stamped
too far in the past or future of the receiver's clock, not newer than the last accepted point
of that hand (out of order or duplicate), or outside the workspace box (and, box or not,
beyond `abs_limit` from the origin).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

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
        if now - stamp > self.max_age_s:
            return "stale_stamp"
        if stamp - now > self.max_future_s:
            return "future_stamp"
        if self.last_stamp is not None and stamp <= self.last_stamp:
            return "out_of_order"
        if any(abs(float(c)) > self.abs_limit for c in p):
            return "outside_workspace"
        if self.box_lo is not None and not all(
                lo <= float(c) <= hi for c, lo, hi in zip(p, self.box_lo, self.box_hi)):
            return "outside_workspace"
        return None

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())


def workspace_box(table_center, table_size, margin: float, height: float) -> tuple:
    """The table's box grown by `margin` on every side, from the floor-side margin up to
    `height` above the table top: where a hand at the table can plausibly be."""
    lo = tuple(float(c) - float(s) / 2 - margin for c, s in zip(table_center, table_size))
    hi = [float(c) + float(s) / 2 + margin for c, s in zip(table_center, table_size)]
    hi[2] = float(table_center[2]) + float(table_size[2]) / 2 + height
    return lo, tuple(hi)
