"""Which /scene contents the belief tracker may use, and its rejection counters (pure: no rclpy).

Hand points are checked by `hand_filter.HandFilter`; this module checks the scene (each object
on its own: a bad object is dropped, the good ones are kept) and the human ids it names, and
holds the counters. Counter keys follow the convention of every hrc node's /diagnostics:
``rejected_total``, ``rejected.<input>.<reason>`` and ``watchdog.<input>`` (one per firing).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Sequence

from hrc_common.counters import Rejections  # noqa: F401 (the tracker's counters)

HUMAN_ID = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")
MAX_HUMANS = 16
ABS_LIMIT_M = 100.0      # hand points and cans beyond this from the origin are garbage


@dataclass
class SceneCheck:
    ids: list = field(default_factory=list)          # goal ids, scene order
    goals: list = field(default_factory=list)        # goal points (x, y, z)
    box_ok: bool = False                              # the table pose/size are usable
    rejected: list = field(default_factory=list)      # (reason, detail) per dropped object


def check_scene_objects(objects: Sequence, goal_height_fraction: float = 1.0,
                        abs_limit: float = ABS_LIMIT_M) -> SceneCheck:
    """objects: (id, (x, y, z), height). An object is dropped when its id is empty or repeats,
    or its goal point (base + fraction * height) is not finite or beyond abs_limit."""
    out = SceneCheck()
    for oid, pos, height in objects:
        oid = str(oid)
        v = (float(pos[0]), float(pos[1]), float(pos[2]) + goal_height_fraction * float(height))
        if not oid:
            out.rejected.append(("empty_id", "object with an empty id"))
        elif oid in out.ids:
            out.rejected.append(("duplicate_id", f"object {oid!r} twice"))
        elif not all(math.isfinite(c) for c in v):
            out.rejected.append(("non_finite", f"object {oid!r} has NaN/inf"))
        elif any(abs(c) > abs_limit for c in v):
            out.rejected.append(("outside_workspace", f"object {oid!r} beyond {abs_limit:g} m"))
        else:
            out.ids.append(oid)
            out.goals.append(v)
    return out


def table_ok(center: Sequence[float], size: Sequence[float], abs_limit: float = ABS_LIMIT_M) -> bool:
    vals = [float(c) for c in tuple(center) + tuple(size)]
    return all(math.isfinite(c) and abs(c) <= abs_limit for c in vals) and min(size) > 0


def human_id_reason(human_id: str, tracked: int, max_humans: int = MAX_HUMANS) -> str | None:
    """Why a human id from /scene cannot be tracked (it becomes a topic name), or None."""
    if not HUMAN_ID.match(str(human_id)):
        return "bad_human_id"
    if tracked >= max_humans:
        return "too_many_humans"
    return None
