"""Joint trajectories as the world executes them: validation and jerk-limited tracking.

The joint_trajectory_controller interface (trajectory_msgs/JointTrajectory) names joints and
gives way points with positions, optional velocities and accelerations, and time_from_start;
`validate` checks one against the robot's joints and limits. `Tracker` follows it with
Ruckig (time-optimal, jerk-limited, all joints time-synchronised) within the UR5e's
velocity, acceleration and jerk limits, whatever it was asked to do: a too-fast command is
executed late, not faster.

The way points are followed in order, each reached with its velocity and acceleration
(zero when not given: the arm comes to rest at a positions-only point). A motion whose
current velocity, acceleration and target lie on one line through the target is planned as
one Ruckig profile along that line, so the arm stays exactly on the straight segment (a
roadmap edge, as collision-checked) even when a new command arrives mid-motion; a motion
off such a line is a 6-DOF time-synchronised profile. A way point's time is honoured from
rest (Ruckig's minimum duration); from a moving state the arm goes as fast as it may.

The safety layer's speed scale sigma caps the speed at sigma times the limits (the profile
is re-planned from the arm's state when sigma changes; the path does not change). Pure
numpy + ruckig: the world core and the headless runner share it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import ruckig

MIN_SCALE = 1e-3        # a speed scale below this is a stop (Ruckig needs a speed limit > 0)
COLLINEAR_TOL = 1e-9    # relative residual below which a state lies on the target's line
REST_TOL = 1e-9         # rad/s, rad/s^2: a state this slow is at rest


class TrajectoryError(ValueError):
    """A trajectory the world refuses; `field` names what was wrong (for logs and counters)."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field


@dataclass(frozen=True)
class Trajectory:
    """Way points in the robot's joint order, times relative to when it starts."""
    times: np.ndarray          # (K,) seconds, strictly increasing, >= 0
    positions: np.ndarray      # (K, n) radians
    velocities: np.ndarray | None = None     # (K, n) rad/s; None: at rest at every point
    accelerations: np.ndarray | None = None  # (K, n) rad/s^2; None: zero

    @property
    def end(self) -> np.ndarray:
        return self.positions[-1]

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def point(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of way point k."""
        n = self.positions.shape[1]
        v = self.velocities[k] if self.velocities is not None else np.zeros(n)
        a = self.accelerations[k] if self.accelerations is not None else np.zeros(n)
        return self.positions[k], v, a


def _vector(k: int, name: str, values, n: int, order: list[int]) -> np.ndarray | None:
    if values is None or len(values) == 0:
        return None
    x = np.asarray(values, dtype=float).reshape(-1)
    if x.shape != (n,):
        raise TrajectoryError(f"points[{k}].{name}", f"{x.size} values for {n} joints")
    if not np.all(np.isfinite(x)):
        raise TrajectoryError(f"points[{k}].{name}", "NaN or inf")
    return x[order]


def validate(joint_names: Sequence[str], points, robot_joints: Sequence[str],
             lower: np.ndarray, upper: np.ndarray, limit_tolerance: float = 1e-6,
             velocity_limits=None, acceleration_limits=None) -> Trajectory:
    """Check names, counts, finiteness, limits and times; reorder to the robot's joint order.

    points is a sequence of (positions, time_from_start_seconds[, velocities[,
    accelerations]]); empty velocities or accelerations mean "not given". Velocities and
    accelerations beyond the limits (when given) are refused: the arm could not reach them.
    Raises TrajectoryError.
    """
    names = [str(n) for n in joint_names]
    robot_joints = list(robot_joints)
    unknown = [n for n in names if n not in robot_joints]
    if unknown:
        raise TrajectoryError("joint_names", f"unknown joint(s) {unknown}")
    if len(set(names)) != len(names):
        raise TrajectoryError("joint_names", f"duplicate joint names {names}")
    missing = [n for n in robot_joints if n not in names]
    if missing:
        raise TrajectoryError("joint_names", f"missing joint(s) {missing}")
    pts = list(points)
    if not pts:
        raise TrajectoryError("points", "empty point list")
    n = len(robot_joints)
    order = [names.index(j) for j in robot_joints]
    pos = np.empty((len(pts), n))
    vel = np.zeros((len(pts), n))
    acc = np.zeros((len(pts), n))
    any_vel = any_acc = False
    times = np.empty(len(pts))
    for k, point in enumerate(pts):
        point = tuple(point)
        q, t = point[0], point[1]
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (len(names),):
            raise TrajectoryError(f"points[{k}].positions",
                                  f"{q.size} values for {len(names)} joints")
        if not np.all(np.isfinite(q)):
            raise TrajectoryError(f"points[{k}].positions", "NaN or inf")
        t = float(t)
        if not np.isfinite(t) or t < 0:
            raise TrajectoryError(f"points[{k}].time_from_start", f"{t!r} is not finite and >= 0")
        pos[k] = q[order]
        times[k] = t
        for name, out, limits in (("velocities", vel, velocity_limits),
                                  ("accelerations", acc, acceleration_limits)):
            idx = 2 if name == "velocities" else 3
            x = _vector(k, name, point[idx] if len(point) > idx else None, n, order)
            if x is None:
                continue
            if limits is not None and np.any(np.abs(x) > np.asarray(limits) + limit_tolerance):
                j = int(np.argmax(np.abs(x) - np.asarray(limits)))
                raise TrajectoryError(f"points[{k}].{name}",
                                      f"{robot_joints[j]}: {x[j]:.3f} beyond the limit "
                                      f"{float(np.asarray(limits)[j]):.3f}")
            out[k] = x
            any_vel |= name == "velocities"
            any_acc |= name == "accelerations"
    low = pos < np.asarray(lower) - limit_tolerance
    high = pos > np.asarray(upper) + limit_tolerance
    if low.any() or high.any():
        k, j = np.argwhere(low | high)[0]
        raise TrajectoryError(f"points[{k}].positions",
                              f"{robot_joints[j]} = {pos[k, j]:.4f} rad outside "
                              f"[{lower[j]:.4f}, {upper[j]:.4f}]")
    if np.any(np.diff(times) <= 0):
        raise TrajectoryError("points.time_from_start", "times must strictly increase")
    return Trajectory(times=times, positions=pos, velocities=vel if any_vel else None,
                      accelerations=acc if any_acc else None)


def line_limits(direction: np.ndarray, limits: np.ndarray) -> float:
    """The largest rate along a unit joint-space direction with every joint within its limit."""
    d = np.abs(np.asarray(direction, dtype=float))
    with np.errstate(divide="ignore"):
        return float(np.min(np.where(d > 0, np.asarray(limits, float) / np.maximum(d, 1e-300),
                                     np.inf)))


def _off_line(x: np.ndarray, u: np.ndarray) -> float:
    """|x - (x.u) u|: the part of x across the unit direction u."""
    return float(np.linalg.norm(x - (x @ u) * u))


class _Plan:
    """One Ruckig profile and how to read the joint state off it at time tau."""

    def __init__(self, traj, origin=None, direction=None, hold_velocity=None):
        self.traj = traj
        self.duration = float(traj.duration)
        self.origin = origin          # line profiles: q = origin + s u
        self.direction = direction
        self.hold_velocity = hold_velocity   # velocity interface: cruise on after the profile

    def at(self, tau: float):
        t = min(tau, self.duration)
        p, v, a = (np.asarray(x, dtype=float) for x in self.traj.at_time(t))
        if self.direction is not None:
            p, v, a = self.origin + p[0] * self.direction, v[0] * self.direction, \
                a[0] * self.direction
        if tau > self.duration and self.hold_velocity is not None:
            p = p + self.hold_velocity * (tau - self.duration)
            v, a = self.hold_velocity.copy(), np.zeros_like(a)
        return p, v, a


class Tracker:
    """Follows a Trajectory from the arm's state within velocity, acceleration and jerk limits.

    State: q, v, a (joint positions, velocities, accelerations). Modes: following a
    trajectory's way points (`start`), stopping (`hold`: the fastest stop from the current
    state, as joint_trajectory_controller does for an empty trajectory) and moving at a
    velocity (`move_at`, the world's own evasive motion). `scale` is the safety layer's speed
    scale, set before each `step`.
    """

    def __init__(self, q0: np.ndarray, v_max: np.ndarray, a_max: np.ndarray, j_max: np.ndarray,
                 dt: float):
        self.q = np.asarray(q0, dtype=float).copy()
        self.v = np.zeros_like(self.q)
        self.a = np.zeros_like(self.q)
        self.v_max = np.asarray(v_max, dtype=float)
        self.a_max = np.asarray(a_max, dtype=float)
        self.j_max = np.asarray(j_max, dtype=float)
        self.dt = float(dt)
        self.n = self.q.size
        self._otg = {1: ruckig.Ruckig(1), self.n: ruckig.Ruckig(self.n)}
        self.scale = 1.0
        self.active = False
        self.mode = "idle"            # idle | follow | stop | velocity
        self._traj: Trajectory | None = None
        self._k = 0                   # the way point being approached
        self._t = 0.0                 # time since the trajectory started
        self._plan: _Plan | None = None
        self._tau = 0.0               # time into the current plan
        self._plan_scale = 1.0
        self._velocity = np.zeros_like(self.q)
        self.fallbacks = 0            # 6-DOF profiles that could not be time-synchronised
        self.boundary_retries = 0     # Ruckig inputs solved again off a profile boundary (_solve)

    # -- commands -----------------------------------------------------------------------------
    def start(self, traj: Trajectory) -> None:
        """Replace the current motion; the way points are followed from the current state.

        A trajectory whose first way point is the one the arm is moving to keeps the running
        profile (a re-sent path changes nothing of the motion); any other is planned from
        the arm's position, velocity and acceleration."""
        same = (self.mode == "follow" and self._traj is not None and self._plan is not None
                and self._k < len(self._traj.times) and self._plan_scale == self._effective_scale()
                and all(np.array_equal(x, y) for x, y in zip(self._traj.point(self._k),
                                                             traj.point(0))))
        self._traj, self._k, self._t = traj, 0, 0.0
        self.mode, self.active = "follow", True
        if not same:
            self._replan()

    def hold(self) -> None:
        """Stop as fast as the limits allow, from the arm's state, where it then is (a repeated
        stop keeps the running one)."""
        if self.mode in ("stop", "idle") and self._traj is None:
            return
        self._traj = None
        self.mode, self.active = "stop", True
        self._replan()

    def move_at(self, velocity: np.ndarray, lower=None, upper=None) -> None:
        """Reach the joint velocity `velocity` (time-synchronised) and keep it; with joint
        limits `lower`, `upper`, each joint no faster than it can stop before its limit."""
        self._traj = None
        vel = np.clip(np.asarray(velocity, dtype=float), -self.v_max, self.v_max)
        if lower is not None and upper is not None:
            a, ramp = self.a_max, self.a_max / (2.0 * self.j_max)
            # the velocity is re-chosen every step and reached through a jerk ramp: keep
            # what the arm covers meanwhile (a step and two ramps at its speed) in reserve
            lag = np.abs(self.v) * (self.dt + 4.0 * ramp)

            def stoppable(room):   # v^2 / (2 a) + v a / (2 j) = room
                room = np.maximum(room - lag, 0.0)
                return a * (-ramp + np.sqrt(ramp * ramp + 2.0 * room / a))
            vel = np.clip(vel, -stoppable(self.q - np.asarray(lower)),
                          stoppable(np.asarray(upper) - self.q))
        self._velocity = vel
        self.mode, self.active = "velocity", True
        self._replan()

    # -- what it is doing ---------------------------------------------------------------------
    @property
    def target(self) -> np.ndarray:
        """Where the current motion ends (the last way point, or where a stop ends)."""
        if self.mode == "follow" and self._traj is not None:
            return self._traj.end.copy()
        if self.mode == "stop" and self._plan is not None:
            return self._plan.at(self._plan.duration)[0]
        return self.q.copy()

    @property
    def moving(self) -> bool:
        return bool(np.any(np.abs(self.v) > 1e-6))

    def nominal_velocity(self) -> np.ndarray:
        """The joint velocity the commanded motion is heading for at scale 1 (the safety
        layer's vn): toward the next way point, along the line to it, at the peak speed of a
        time-optimal profile from the arm's speed there (the speed limit on a long segment);
        a stop's own velocity; the commanded velocity of `move_at`; zero when idle."""
        if not self.active or self.mode == "idle":
            return np.zeros_like(self.q)
        if self.mode == "velocity":
            return self._velocity.copy()
        if self.mode == "stop" or self._traj is None:
            return self.v.copy()
        p, vt, _ = self._traj.point(min(self._k, len(self._traj.times) - 1))
        d = p - self.q
        dist = float(np.linalg.norm(d))
        if dist < 1e-12:
            return vt.copy()
        u = d / dist
        v0 = float(self.v @ u)
        vend = float(vt @ u)
        v_line, a_line = line_limits(u, self.v_max), line_limits(u, self.a_max)
        peak = min(v_line, float(np.sqrt(max(0.5 * (v0 * v0 + vend * vend) + a_line * dist, 0.0))))
        return u * max(abs(v0), peak)

    # -- stepping -----------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one dt (re-planning first if the speed scale changed)."""
        if not self.active:
            self.v[:] = 0.0
            self.a[:] = 0.0
            return
        if self._plan is None or self._scale_changed():
            self._replan()
        self._t += self.dt
        self._tau += self.dt
        while self._plan is not None and self._tau >= self._plan.duration \
                and self._plan.hold_velocity is None:
            left = self._tau - self._plan.duration
            self.q, self.v, self.a = self._plan.at(self._plan.duration)
            if not self._finish_plan():
                return
            self._tau = left
        if self._plan is not None:
            self.q, self.v, self.a = self._plan.at(self._tau)

    def _scale_changed(self) -> bool:
        s_new, s_old = self._effective_scale(), self._plan_scale
        return abs(s_new - s_old) > 1e-9

    def _effective_scale(self) -> float:
        s = float(self.scale)
        return 0.0 if s < MIN_SCALE else min(s, 1.0)

    def _finish_plan(self) -> bool:
        """The current profile ended at the state set: on to the next one (True) or done."""
        if self.mode == "follow" and self._traj is not None and self._plan_scale > 0:
            p, v, a = self._traj.point(self._k)
            self.q, self.v, self.a = p.copy(), v.copy(), a.copy()   # exactly on the way point
            self._k += 1
            if self._k < len(self._traj.times):
                self._replan()
                return self._plan is not None
        if self.mode == "follow" and self._plan_scale == 0.0:
            self._plan = None          # stopped by the speed scale; waits for it to rise
            self.v[:] = 0.0
            self.a[:] = 0.0
            return False
        if np.any(np.abs(self.v) > REST_TOL) and self.mode == "follow":
            # ended at a moving way point with nothing after it: stop from there
            self.mode = "stop"
            self._replan()
            return self._plan is not None
        self.v[:] = 0.0
        self.a[:] = 0.0
        self.active, self.mode, self._plan = False, "idle", None
        return False

    # -- planning -----------------------------------------------------------------------------
    def _replan(self) -> None:
        self._tau = 0.0
        sigma = self._effective_scale()
        self._plan_scale = sigma
        if self.mode == "follow" and self._traj is not None:
            if sigma == 0.0:
                self._plan = self._stop_plan()
            else:
                self._plan = self._position_plan(sigma)
        elif self.mode == "stop":
            self._plan = self._stop_plan()
        elif self.mode == "velocity":
            self._plan = self._velocity_plan(max(sigma, MIN_SCALE))
        else:
            self._plan = None

    def _at_rest(self) -> bool:
        return bool(np.all(np.abs(self.v) <= REST_TOL) and np.all(np.abs(self.a) <= REST_TOL))

    def _position_plan(self, sigma: float) -> _Plan | None:
        p, vt, at = self._traj.point(self._k)
        d = p - self.q
        dist = float(np.linalg.norm(d))
        min_duration = None
        if sigma >= 1.0 and self._at_rest():
            wait = float(self._traj.times[self._k]) - self._t
            min_duration = wait if wait > 0 else None
        if dist < 1e-12 and np.allclose(self.v, vt, atol=REST_TOL) \
                and np.allclose(self.a, at, atol=REST_TOL):
            return _Plan(_StaticTrajectory(p, vt, at, min_duration or 0.0))
        if dist > 1e-12:
            u = d / dist
            scale = max(1.0, float(np.max(np.abs(np.concatenate([self.v, self.a, vt, at])))))
            if all(_off_line(x, u) <= COLLINEAR_TOL * scale for x in (self.v, self.a, vt, at)):
                return self._line_plan(u, dist, vt @ u, at @ u, sigma, min_duration)
        return self._joint_plan(p, vt, at, sigma, min_duration)

    def _line_plan(self, u, dist, v_end, a_end, sigma, min_duration=None) -> _Plan:
        inp = ruckig.InputParameter(1)
        inp.current_position = [0.0]
        inp.current_velocity = [float(self.v @ u)]
        inp.current_acceleration = [float(self.a @ u)]
        inp.target_position = [dist]
        inp.target_velocity = [float(v_end)]
        inp.target_acceleration = [float(a_end)]
        v_max, a_max, j_max = sigma * line_limits(u, self.v_max), line_limits(u, self.a_max), \
            line_limits(u, self.j_max)
        v0, a0 = inp.current_velocity[0], inp.current_acceleration[0]
        reach = abs(v0 + a0 * abs(a0) / (2.0 * j_max))   # speed once the acceleration is 0
        if v_max < reach <= v_max * (1.0 + 1e-6):
            v_max = reach * (1.0 + 1e-12)   # a profile sampled at its limit: rounding only
        inp.max_velocity = [v_max]
        inp.max_acceleration = [a_max]
        inp.max_jerk = [j_max]
        if min_duration:
            inp.minimum_duration = float(min_duration)
        traj = ruckig.Trajectory(1)
        self._solve(1, inp, traj)
        return _Plan(traj, origin=self.q.copy(), direction=u.copy())

    def _joint_input(self, sigma: float):
        inp = ruckig.InputParameter(self.n)
        inp.current_position = self.q.tolist()
        inp.current_velocity = self.v.tolist()
        inp.current_acceleration = self.a.tolist()
        inp.max_velocity = (sigma * self.v_max).tolist()
        inp.max_acceleration = self.a_max.tolist()
        inp.max_jerk = self.j_max.tolist()
        return inp

    def _solve(self, dofs: int, inp, traj):
        """Ruckig's calculate; where it fails on an input at the exact boundary between two
        profile shapes (Ruckig 0.19 raises there, e.g. a rest-to-rest distance of exactly
        2 a^3 / j^2), again with the jerk limits a relative 1e-9 lower, which stays within
        the limits and off the boundary."""
        try:
            return self._otg[dofs].calculate(inp, traj)
        except ruckig.RuckigError:
            self.boundary_retries += 1
            inp.max_jerk = [j * (1.0 - 1e-9) for j in inp.max_jerk]
            return self._otg[dofs].calculate(inp, traj)

    def _calculate(self, inp, dofs: int):
        """Ruckig, time-synchronised; unsynchronised profiles where that is infeasible."""
        traj = ruckig.Trajectory(dofs)
        try:
            result = self._solve(dofs, inp, traj)
            ok = result in (ruckig.Result.Working, ruckig.Result.Finished)
        except (RuntimeError, ruckig.RuckigError):
            ok = False
        if not ok:
            self.fallbacks += 1
            inp.synchronization = ruckig.Synchronization.No
            self._solve(dofs, inp, traj)
        return traj

    def _joint_plan(self, p, vt, at, sigma, min_duration=None) -> _Plan:
        inp = self._joint_input(sigma)
        inp.target_position = p.tolist()
        inp.target_velocity = vt.tolist()
        inp.target_acceleration = at.tolist()
        if min_duration:
            inp.minimum_duration = float(min_duration)
        return _Plan(self._calculate(inp, self.n))

    def _stop_plan(self) -> _Plan:
        """The fastest stop: along the line of the motion when velocity and acceleration lie
        on one (the path does not leave it), each joint on its own otherwise."""
        speed = float(np.linalg.norm(self.v))
        ref = self.v if speed > REST_TOL else self.a
        norm = float(np.linalg.norm(ref))
        if norm <= REST_TOL:
            return _Plan(_StaticTrajectory(self.q.copy(), np.zeros(self.n), np.zeros(self.n), 0.0))
        u = ref / norm
        scale = max(1.0, float(np.max(np.abs(np.concatenate([self.v, self.a])))))
        if _off_line(self.v, u) <= COLLINEAR_TOL * scale and _off_line(self.a, u) <= COLLINEAR_TOL * scale:
            inp = ruckig.InputParameter(1)
            inp.control_interface = ruckig.ControlInterface.Velocity
            inp.current_position = [0.0]
            inp.current_velocity = [float(self.v @ u)]
            inp.current_acceleration = [float(self.a @ u)]
            inp.target_velocity = [0.0]
            inp.target_acceleration = [0.0]
            inp.max_velocity = [line_limits(u, self.v_max)]
            inp.max_acceleration = [line_limits(u, self.a_max)]
            inp.max_jerk = [line_limits(u, self.j_max)]
            traj = ruckig.Trajectory(1)
            self._solve(1, inp, traj)
            return _Plan(traj, origin=self.q.copy(), direction=u)
        inp = self._joint_input(1.0)
        inp.control_interface = ruckig.ControlInterface.Velocity
        inp.synchronization = ruckig.Synchronization.No
        inp.target_velocity = [0.0] * self.n
        inp.target_acceleration = [0.0] * self.n
        traj = ruckig.Trajectory(self.n)
        self._solve(self.n, inp, traj)
        return _Plan(traj)

    def _velocity_plan(self, sigma: float) -> _Plan:
        target = np.clip(self._velocity, -sigma * self.v_max, sigma * self.v_max)
        inp = self._joint_input(1.0)
        inp.control_interface = ruckig.ControlInterface.Velocity
        # each joint as fast as it may: the direction is re-chosen every step (the retreat)
        inp.synchronization = ruckig.Synchronization.No
        inp.target_velocity = target.tolist()
        inp.target_acceleration = [0.0] * self.n
        traj = ruckig.Trajectory(self.n)
        self._solve(self.n, inp, traj)
        return _Plan(traj, hold_velocity=target)


class _StaticTrajectory:
    """A profile that stays at one state (a way point already reached), for `duration` s."""

    def __init__(self, p, v, a, duration: float):
        self._state = (np.asarray(p, float).copy(), np.asarray(v, float).copy(),
                       np.asarray(a, float).copy())
        self.duration = float(duration)

    def at_time(self, _t):
        return tuple(x.copy() for x in self._state)
