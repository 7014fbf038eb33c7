"""Evasive retreat: with a hand closing on the arm, the arm backs away from it.

Speed and separation monitoring (hrc_sim.safety) stops the arm when a hand comes closer
than the protective separation distance; a simulated (or real) hand that does not look at
the robot then walks into the standing arm. The retreat is the layer's answer to that: while
a hand is within `distance` of the arm (or, for a fast hand, within its closing speed times
`lead_time`) and moving toward it faster than `closing_speed`, or is within `keep_out` at all, the world drives the arm away from the hands, re-deciding every
step between two joint-space directions at full speed (within the acceleration limits):
- back along the path the arm has recorded (the path it travelled itself, so clear of the
  table and the cans, which only ever disappear);
- up the gradient of the near hand-capsule clearances (weighted toward the closest pairs;
  joint-space Jacobian by finite differences), projected so that no near clearance
  shrinks, nor the table's or a can's once it is under `scene_margin`, at full speed and
  with joints at their limits held.

A direction is allowed only if it is *separating*: the clearance of every pair within
`distance + margin` grows, or shrinks by at most `separating_tolerance` m/s. The way back
is preferred when it separates at half the best rate or more; with no separating direction
the arm stops within its acceleration limits, as under the plain monitor. The retreat ends when no hand near the arm
is closing and every hand is `margin` beyond `keep_out`; the arm then holds and the
planner's next command takes over (commands that arrive during a retreat are not executed).

Pure numpy, no rclpy: the world core and the headless runner share it. docs/SAFETY.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrc_prm.geometry import segment_point_distance
from hrc_sim.trajectory import Trajectory


@dataclass(frozen=True)
class RetreatParams:
    """Options of the evasive retreat (SI units; joint-space lengths in rad)."""
    enabled: bool = True
    distance: float = 0.25              # m: a closing hand within this clearance triggers
    lead_time: float = 0.6              # s: ... or within its closing speed times this
    keep_out: float = 0.10              # m: a hand within this clearance triggers, closing or not
    scene_margin: float = 0.05          # m: below this table/can clearance do not approach them
    fd_step: float = 1e-3               # rad: finite-difference step of the gradient
    closing_speed: float = 0.05         # m/s: hand speed toward the arm that counts as closing
    margin: float = 0.10                # m: hands this far beyond `distance` end the retreat
    separating_tolerance: float = 0.02  # m/s: largest shrink rate of a near clearance
    spacing: float = 0.05               # rad: recorded path samples this far apart
    history: int = 400                  # samples kept (at 0.05 rad: 20 rad of path)

    def validated(self) -> "RetreatParams":
        for name in ("distance", "lead_time", "keep_out", "closing_speed", "margin", "separating_tolerance",
                     "spacing", "scene_margin", "fd_step"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"RetreatParams.{name} must be finite and >= 0, got {v!r}")
        if self.spacing <= 0 or self.fd_step <= 0 or int(self.history) < 2:
            raise ValueError("RetreatParams: spacing and fd_step must be > 0 and "
                             "history >= 2")
        return self


def closing_speeds(a, b, hands, hand_velocities):
    """Each hand's speed toward each arm capsule's closest point (M, L), from capsule end
    points a, b (L, 3): positive while the hand approaches that capsule."""
    H = np.asarray(hands, dtype=float).reshape(-1, 3)
    Vh = np.asarray(hand_velocities, dtype=float).reshape(-1, 3)
    Vh = np.where(np.isfinite(Vh), Vh, 0.0)
    seg = b - a
    t = np.clip(((H[:, None, :] - a[None]) * seg).sum(-1) / np.maximum((seg * seg).sum(-1), 1e-18),
                0.0, 1.0)
    diff = H[:, None, :] - (a[None] + t[..., None] * seg)
    u = diff / np.maximum(np.sqrt((diff * diff).sum(-1)), 1e-12)[..., None]   # arm -> hand
    return -(Vh[:, None, :] * u).sum(-1)


class Retreat:
    """The recorded path, the choice of direction and the retreat's state for one arm."""

    def __init__(self, robot, q0, params: RetreatParams | None = None):
        self.params = (params or RetreatParams()).validated()
        self.robot = robot
        self.v_max = np.asarray(robot.velocity_limits, dtype=float)
        self.a_max = np.asarray(robot.acceleration_limits, dtype=float)
        self.lower = np.asarray(robot.joint_lower, dtype=float)
        self.upper = np.asarray(robot.joint_upper, dtype=float)
        self.radii = np.asarray(robot.capsule_radii, dtype=float)
        self.path: list[np.ndarray] = [np.asarray(q0, dtype=float).copy()]
        self.active = False
        self.source = ""        # "path" or "gradient": the direction of the last step

    # -- the path ------------------------------------------------------------------------
    def reset(self, q) -> None:
        """Forget the path: the arm was put at q (not driven there)."""
        self.active = False
        self.path = [np.asarray(q, dtype=float).copy()]

    def record(self, q) -> None:
        """Extend the path with the arm's configuration (not while retreating)."""
        if self.active:
            return
        q = np.asarray(q, dtype=float)
        if np.linalg.norm(q - self.path[-1]) >= self.params.spacing:
            self.path.append(q.copy())
            if len(self.path) > self.params.history:
                del self.path[0]

    def _path_direction(self, q) -> np.ndarray | None:
        """Unit-speed joint velocity toward the recorded point behind the arm (points the arm
        has reached are dropped); None when the path is used up."""
        while self.path and np.max(np.abs(self.path[-1] - q)) < 1e-3:
            if len(self.path) == 1:
                return None
            self.path.pop()
        step = self.path[-1] - q
        return step / max(float(np.max(np.abs(step) / self.v_max)), 1e-12)

    # -- the clearance rates ------------------------------------------------------------
    def _jacobians(self, q, hands, hand_radius, boxes):
        """Clearances (M, L) of hands to capsules and their joint-space Jacobian (M, L, 6) by
        finite differences; the scene clearance and its gradient (6,) (None without boxes);
        the capsules' end points at q (L, 3) x 2."""
        h = self.params.fd_step
        qs = np.vstack([q, q + h * np.eye(6)])
        a, b, r = self.robot.link_capsules(qs)
        H = np.asarray(hands, float).reshape(-1, 3)
        C = segment_point_distance(a[:, None], b[:, None], H[None, :, None, :]) - r - hand_radius
        J = np.moveaxis((C[1:] - C[0][None]) / h, 0, -1)
        scene = None
        if boxes is not None and len(boxes):
            sd = np.asarray(self.robot.distance_to_boxes(qs, boxes), float)
            scene = (float(sd[0]), (sd[1:] - sd[0]) / h)
        return C[0], J, scene, (a[0], b[0])

    def _best_rate_direction(self, q, clear, J, scene) -> np.ndarray | None:
        """A joint velocity within the speed limits that separates from the closest hands:
        the clearance gradient weighted toward the closest pairs, projected (an active set of
        at most a few rows) until no near pair's clearance, nor the scene clearance once it
        is under `scene_margin`, shrinks, and with no joint driven into its limit. None if it
        gains less than 1 cm/s. (A linear programme finds a slightly better direction but
        costs 5-10 ms a step, against 0.2 ms for this.)"""
        p = self.params
        near = clear < p.distance + p.margin
        if not near.any():
            return None
        Jn, cn = J[near], clear[near]                               # (K, 6), (K,)
        movable = np.linalg.norm(Jn, axis=1) > 1e-6                 # the base does not move
        if not movable.any():
            return None
        w = np.where(movable, np.exp(-(cn - cn[movable].min()) / 0.03), 0.0)
        goal = (w @ Jn) / w.sum()
        rows = [Jn[movable]]
        if scene is not None and scene[0] < p.scene_margin:
            rows.append(scene[1][None])
        A = np.vstack(rows)
        free = ~(((q - self.lower) < 0.05) | ((self.upper - q) < 0.05))
        A, g = A * free, goal * free      # joints at a limit are held (either way: simple)
        active: list[int] = []
        v = g.copy()
        for _ in range(8):                # project out the most violated constraint
            r = A @ v
            k = int(np.argmin(r))
            if r[k] >= -1e-9 * max(1.0, float(np.linalg.norm(v))):
                break
            active.append(k)
            B = A[sorted(set(active))]
            # v = g projected onto {B v = 0}: the least change that holds the active rows
            v = g - B.T @ np.linalg.lstsq(B @ B.T, B @ g, rcond=None)[0]
        else:
            return None
        scale = float(np.max(np.abs(v) / self.v_max))
        if scale < 1e-12:
            return None
        v = v / scale
        return v if float(goal @ v) >= 0.01 else None

    # -- the decision --------------------------------------------------------------------
    def reach(self, hand_toward):
        """The trigger distance per pair: `distance`, or more for a fast hand (its closing
        speed times `lead_time`: the arm needs time to get going)."""
        return np.maximum(self.params.distance, np.maximum(hand_toward, 0.0) * self.params.lead_time)

    def wanted(self, clearance, hand_toward) -> bool:
        """A hand within reach of the arm closes on it, or one is within `keep_out`."""
        p = self.params
        if np.any(clearance < p.keep_out):
            return True
        return bool(np.any((clearance < self.reach(hand_toward)) & (hand_toward > p.closing_speed)))

    def can_end(self, clearance, hand_toward) -> bool:
        p = self.params
        if np.any(clearance < p.keep_out + p.margin):
            return False
        near = clearance < self.reach(hand_toward) + p.margin
        return not bool(np.any(near & (hand_toward > p.closing_speed)))

    def direction(self, q, hands, hand_velocities, hand_radius, boxes=None, velocity=None):
        """This retreat step's joint velocity (None: no direction separates), with the pair
        kinematics at the arm's pose: clearances (M, L) and the hands' speeds toward the arm.

        A direction separates when every near pair's clearance rate (Jacobian times v) is at
        least -`separating_tolerance`. The way back along the path is taken when it separates
        and its rate falls short of the best rate the linear programme finds by at most half
        of that (it is known free of the scene); otherwise the programme's direction. With
        the arm's joint `velocity`, the two rates compared are the means over the next
        `lead_time`, the turn from that velocity included (at the acceleration limits): a way
        back that first has to reverse a fast arm loses to a direction the arm nearly moves
        in already.
        """
        q = np.asarray(q, dtype=float)
        p = self.params
        clear, J, scene, (a0, b0) = self._jacobians(q, hands, hand_radius, boxes)
        hand_toward = closing_speeds(a0, b0, hands, hand_velocities)
        near = clear < p.distance + p.margin
        v0 = None if velocity is None else np.asarray(velocity, dtype=float)

        def rate(v):
            return float((J[near] @ v).min()) if near.any() else 0.0

        def mean_rate(v):
            if v0 is None or p.lead_time <= 0:
                return rate(v)
            return rate(self._mean_velocity(v0, v, p.lead_time))

        best = self._best_rate_direction(q, clear, J, scene)
        back = self._path_direction(q)
        best_rate = rate(best) if best is not None else -np.inf
        if back is not None and rate(back) >= -p.separating_tolerance and (
                best is None or mean_rate(back) >= mean_rate(best) - 0.5 * abs(mean_rate(best))):
            self.source = "path"
            return back, clear, hand_toward
        if best is None or best_rate < -p.separating_tolerance:
            return None, clear, hand_toward
        self.source = "gradient"
        if np.linalg.norm(self.path[-1] - q) > 1e-3:
            self.path.append(q.copy())  # travelled: the way back from here leads through q
        return best, clear, hand_toward

    def _mean_velocity(self, v0, v, horizon):
        """The mean joint velocity over `horizon` s of a turn from v0 to v at the joints'
        acceleration limits (time-synchronised: a straight line in velocity space)."""
        turn = float(np.max(np.abs(v - v0) / self.a_max))
        if turn <= horizon:
            return (v * (horizon - 0.5 * turn) + v0 * 0.5 * turn) / horizon
        f = 0.5 * horizon / turn                  # the share of the turn made by the horizon
        return v0 + (v - v0) * f

    def start(self) -> None:
        self.active = True

    def stop(self, q) -> None:
        """End the retreat at q; the path keeps what lies behind the arm, then q."""
        if not self.active:
            return
        self.active = False
        q = np.asarray(q, dtype=float)
        if np.linalg.norm(self.path[-1] - q) > 1e-9:
            self.path.append(q.copy())
