"""Which inputs the planner node may use, and the watchdogs on their age (pure: no rclpy).

Wrong types are impossible over DDS, wrong values are not. Every check here returns the
reason a message is unusable (a short word that becomes the counter key
``rejected.<input>.<reason>``, hrc_common.counters) or None, plus the cleaned-up values; the
control loop only counts, logs (throttled) and falls back to a braking arm. Stamps and the
hands' workspace follow the rules every node shares (hrc_common.checks).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from hrc_common.checks import stamp_reason, workspace_box  # noqa: F401 (the planner's rules)
from hrc_common.counters import Rejections  # noqa: F401 (re-exported for the control loop)

PROB_SUM_TOLERANCE = 1e-3      # |sum(p) - 1| above this: not a distribution
CAN_POSITION_TOLERANCE = 0.05  # m: a scene's can this far from the scenario's is not that can


@dataclass
class JointCheck:
    """A /joint_states message in the robot's joint order, or why not."""
    reason: str | None
    detail: str = ""
    q: np.ndarray | None = None
    qdot: np.ndarray | None = None


def check_joint_state(names: Sequence[str], position: Sequence[float], velocity: Sequence[float],
                      stamp: float, now: float, joint_names: Sequence[str],
                      lower: np.ndarray, upper: np.ndarray, last_stamp: float | None = None,
                      max_age: float = 1.0, max_future: float = 0.5,
                      limit_tolerance: float = 1e-3) -> JointCheck:
    """Names: every robot joint exactly once (extra joints are ignored); positions (and
    velocities when given) one finite number per name; positions within the joint limits;
    stamp fresh and newer than the last accepted one."""
    names = [str(n) for n in names]
    if len(set(names)) != len(names):
        return JointCheck("joint_names", f"duplicate joint names {names}")
    missing = [j for j in joint_names if j not in names]
    if missing:
        return JointCheck("joint_names", f"lacks joints {missing} (got {names})")
    pos = np.asarray(position, dtype=float).reshape(-1)
    vel = np.asarray(velocity, dtype=float).reshape(-1)
    if pos.size != len(names) or vel.size not in (0, len(names)):
        return JointCheck("length", f"{pos.size} positions, {vel.size} velocities for "
                                    f"{len(names)} names")
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
        return JointCheck("non_finite", "NaN/inf position or velocity")
    r = stamp_reason(stamp, now, max_age, max_future, last_stamp)
    if r is not None:
        return JointCheck(r, f"stamp {stamp:.3f} (now {now:.3f}, last {last_stamp})")
    idx = [names.index(j) for j in joint_names]
    q = pos[idx]
    bad = (q < np.asarray(lower) - limit_tolerance) | (q > np.asarray(upper) + limit_tolerance)
    if bad.any():
        j = int(np.argmax(bad))
        return JointCheck("outside_limits", f"{joint_names[j]} = {q[j]:.4f} rad outside "
                                            f"[{lower[j]:.4f}, {upper[j]:.4f}]")
    return JointCheck(None, q=q, qdot=vel[idx] if vel.size else None)


def check_hand(point: Sequence[float], frame_id: str, stamp: float, now: float,
               box: tuple, last_stamp: float | None = None, max_age: float = 1.0,
               max_future: float = 0.5, frame: str = "world") -> tuple[str | None, str]:
    """A hand point: finite, in the world frame, inside the workspace box, fresh stamp,
    strictly newer than the last accepted one (duplicates and out-of-order are dropped)."""
    p = np.asarray(point, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        return "non_finite", f"point {p.tolist()}"
    if frame_id not in ("", frame):
        return "wrong_frame", f"frame {frame_id!r}, expected {frame!r}"
    r = stamp_reason(stamp, now, max_age, max_future, last_stamp)
    if r is not None:
        return r, f"stamp {stamp:.3f} (now {now:.3f}, last {last_stamp})"
    lo, hi = box
    if np.any(p < lo) or np.any(p > hi):
        return "outside_workspace", f"point ({', '.join(f'{c:.3g}' for c in p)}) outside the workspace"
    return None, ""


def check_belief(goal_ids: Sequence[str], probabilities: Sequence[float],
                 goal_index: Mapping[str, int], human_id: str = "", expected_human: str = "",
                 stamp: float | None = None, now: float | None = None, max_age: float = 1.0,
                 max_future: float = 0.5) -> tuple[str | None, str, np.ndarray | None]:
    """A GoalBelief: as many probabilities as ids, ids known and unique, probabilities finite,
    >= 0 and summing to 1 (an empty list: no goal left), the right human, a plausible stamp.
    Returns (reason, detail, b) with b over the planner's goal order."""
    ids = [str(g) for g in goal_ids]
    probs = np.asarray(probabilities, dtype=float).reshape(-1)
    if human_id and expected_human and human_id != expected_human:
        return "human_id", f"belief about {human_id!r} on {expected_human!r}'s topic", None
    if probs.size != len(ids):
        return "length", f"{len(ids)} ids, {probs.size} probabilities", None
    if len(set(ids)) != len(ids):
        return "duplicate_id", f"duplicate goal ids {ids}", None
    unknown = [g for g in ids if g not in goal_index]
    if unknown:
        return "unknown_id", f"unknown cans {unknown[:5]}", None
    if not np.all(np.isfinite(probs)):
        return "non_finite", "NaN/inf probability", None
    if np.any(probs < 0):
        return "negative", f"negative probability {float(probs.min()):g}", None
    if ids and abs(float(probs.sum()) - 1.0) > PROB_SUM_TOLERANCE:
        return "not_normalised", f"probabilities sum to {float(probs.sum()):g}", None
    if stamp is not None and now is not None:
        r = stamp_reason(stamp, now, max_age, max_future)
        if r is not None:
            return r, f"stamp {stamp:.3f} (now {now:.3f})", None
    b = np.zeros(len(goal_index))
    for g, pr in zip(ids, probs):
        b[goal_index[g]] = pr
    return None, "", b


@dataclass
class SceneObjectIn:
    id: str
    position: tuple
    radius: float = 0.0
    height: float = 0.0


def check_scene(objects: Sequence[SceneObjectIn], can_positions: Mapping[str, np.ndarray],
                scenario: str = "", expected_scenario: str = "", frame_id: str = "",
                frame: str = "world",
                tolerance: float = CAN_POSITION_TOLERANCE) -> tuple[str | None, str, set | None]:
    """A Scene: the planner's scenario and frame; every object a known can, once, with finite
    values, where the scenario has it (cans do not move on the table). Returns the ids left."""
    if scenario and expected_scenario and scenario != expected_scenario:
        return "scenario", f"scene of {scenario!r}, planning {expected_scenario!r}", None
    if frame_id not in ("", frame):
        return "wrong_frame", f"frame {frame_id!r}", None
    ids = [str(o.id) for o in objects]
    if len(set(ids)) != len(ids):
        return "duplicate_id", f"duplicate object ids {sorted(ids)[:8]}", None
    for o in objects:
        vals = tuple(float(v) for v in o.position) + (float(o.radius), float(o.height))
        if not all(math.isfinite(v) for v in vals):
            return "non_finite", f"object {o.id!r} has NaN/inf", None
        if o.id not in can_positions:
            return "unknown_id", f"unknown can {o.id!r}", None
        d = float(np.linalg.norm(np.asarray(o.position, float) - can_positions[o.id]))
        if d > tolerance:
            return "position_mismatch", f"{o.id!r} {d:.3f} m from its scenario position", None
    return None, "", set(ids)


@dataclass
class Watchdog:
    """Age watchdog of one input: stale when nothing arrived for `timeout` s (never arrived
    counts as stale); `update` tells when it fires (fresh -> stale) and recovers."""
    name: str
    timeout: float
    last: float = -math.inf
    stale: bool = True
    fired: int = 0

    max_gap: float = 0.0      # longest time between two valid messages so far (diagnostics)

    def feed(self, now: float) -> None:
        if math.isfinite(self.last):
            self.max_gap = max(self.max_gap, now - self.last)
        self.last = now

    def age(self, now: float) -> float:
        return now - self.last

    def is_stale(self, now: float) -> bool:
        return self.timeout > 0 and now - self.last > self.timeout

    def update(self, now: float) -> str | None:
        """'fired' on the fresh -> stale edge, 'recovered' on stale -> fresh, else None."""
        s = self.is_stale(now)
        edge = None
        if s and not self.stale:
            self.fired += 1
            edge = "fired"
        elif not s and self.stale:
            edge = "recovered"
        self.stale = s
        return edge
