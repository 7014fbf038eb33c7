"""Joint trajectories as the world executes them: validation and limit-respecting tracking.

The joint_trajectory_controller interface (trajectory_msgs/JointTrajectory) names joints and
gives way points with time_from_start; this module checks one against the robot's joints and
limits, and follows it with a per-joint rate limiter so the arm never exceeds its velocity
or acceleration limits, whatever it was asked to do (a too-fast command is executed late,
not faster). Pure numpy: the world core and the headless runner share it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np


class TrajectoryError(ValueError):
    """A trajectory the world refuses; `field` names what was wrong (for logs and counters)."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field


@dataclass(frozen=True)
class Trajectory:
    """Way points in the robot's joint order, times relative to when it was accepted."""
    times: np.ndarray      # (K,) seconds, strictly increasing, >= 0
    positions: np.ndarray  # (K, n) radians

    @property
    def end(self) -> np.ndarray:
        return self.positions[-1]

    @property
    def duration(self) -> float:
        return float(self.times[-1])


def validate(joint_names: Sequence[str], points, robot_joints: Sequence[str],
             lower: np.ndarray, upper: np.ndarray, limit_tolerance: float = 1e-6) -> Trajectory:
    """Check names, counts, finiteness, limits and times; reorder to the robot's joint order.

    points is a sequence of (positions, time_from_start_seconds). Raises TrajectoryError.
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
    order = [names.index(j) for j in robot_joints]
    pos = np.empty((len(pts), len(robot_joints)))
    times = np.empty(len(pts))
    for k, (q, t) in enumerate(pts):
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
    low = pos < np.asarray(lower) - limit_tolerance
    high = pos > np.asarray(upper) + limit_tolerance
    if low.any() or high.any():
        k, j = np.argwhere(low | high)[0]
        raise TrajectoryError(f"points[{k}].positions",
                              f"{robot_joints[j]} = {pos[k, j]:.4f} rad outside "
                              f"[{lower[j]:.4f}, {upper[j]:.4f}]")
    if np.any(np.diff(times) <= 0):
        raise TrajectoryError("points.time_from_start", "times must strictly increase")
    return Trajectory(times=times, positions=pos)


class Tracker:
    """Follows a Trajectory from the current state within velocity and acceleration limits.

    Each step aims at the reference one step ahead (dead-beat), clamped to the speed limit,
    to the speed from which the arm can still stop at the final way point, and to the change
    of speed the acceleration limit allows.
    """

    def __init__(self, q0: np.ndarray, v_max: np.ndarray, a_max: np.ndarray, dt: float):
        self.q = np.asarray(q0, dtype=float).copy()
        self.v = np.zeros_like(self.q)
        self.v_max = np.asarray(v_max, dtype=float)
        self.a_max = np.asarray(a_max, dtype=float)
        self.dt = float(dt)
        self._times = np.array([0.0])
        self._pos = self.q[None, :].copy()
        self._t = 0.0
        self.active = False
        # Time scaling (the safety layer's speed scale): the reference clock runs at `scale`
        # and the speed limits shrink by it, so the commanded path is kept, only slower.
        self.scale = 1.0

    def start(self, traj: Trajectory) -> None:
        """Replace the current motion; starts at the current state (times from now)."""
        if traj.times[0] > 0:
            self._times = np.concatenate([[0.0], traj.times])
            self._pos = np.vstack([self.q, traj.positions])
        else:
            self._times, self._pos = traj.times.copy(), traj.positions.copy()
        self._t = 0.0
        self.active = True

    def hold(self) -> None:
        """Stop as fast as the acceleration limit allows, where the arm then is."""
        stop = self.q + self.v * np.abs(self.v) / (2.0 * self.a_max)
        self._times, self._pos = np.array([0.0]), stop[None, :]
        self._t = 0.0
        self.active = True

    @property
    def target(self) -> np.ndarray:
        return self._pos[-1].copy()

    def reference(self, t: float) -> np.ndarray:
        if t >= self._times[-1]:
            return self._pos[-1].copy()
        return np.array([np.interp(t, self._times, self._pos[:, j]) for j in range(self.q.size)])

    def nominal_velocity(self) -> np.ndarray:
        """The commanded joint velocity at scale 1 (the reference's slope now, within the
        speed limits); where the arm moves faster than that (catching up, braking) its own
        velocity divided by the scale. Zero when nothing is commanded and the arm rests."""
        if not self.active:
            return np.zeros_like(self.q)
        t, times = self._t, self._times
        if len(times) >= 2 and t < times[-1]:
            k = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
            k = max(k, 0)
            slope = (self._pos[k + 1] - self._pos[k]) / (times[k + 1] - times[k])
        else:
            slope = np.zeros_like(self.q)
        own = self.v / max(self.scale, 0.05)
        vn = np.where(np.abs(own) > np.abs(slope), own, slope)
        # the arm still has to travel to the end (late: a command faster than the limits)
        rest = np.where(np.abs(vn) > 0, vn, np.sign(self._pos[-1] - self.q) * self.v_max
                        * (np.abs(self._pos[-1] - self.q) > 1e-9))
        return np.clip(rest, -self.v_max, self.v_max)

    def reference_velocity(self) -> np.ndarray:
        """The slope of the commanded reference now (zero at its end or when idle)."""
        t, times = self._t, self._times
        if not self.active or len(times) < 2 or t >= times[-1]:
            return np.zeros_like(self.q)
        k = max(min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2), 0)
        return (self._pos[k + 1] - self._pos[k]) / (times[k + 1] - times[k])

    def step(self) -> None:
        if not self.active:  # arrived: hold exactly still
            self.v[:] = 0.0
            return
        dt, a = self.dt, self.a_max
        self._t += dt if self.scale == 1.0 else dt * self.scale
        q_ref = self.reference(self._t)
        q_end = self._pos[-1]
        v_lim = self.v_max if self.scale == 1.0 else self.v_max * self.scale
        v_des = np.clip((q_ref - self.q) / dt, -v_lim, v_lim)
        # Braking cap toward the final point (discrete constant-deceleration profile).
        e_end = q_end - self.q
        v_cap = -0.5 * a * dt + np.sqrt((0.5 * a * dt) ** 2 + 2.0 * a * np.abs(e_end))
        toward = np.sign(v_des) == np.sign(e_end)
        v_des = np.where(toward, np.clip(v_des, -v_cap, v_cap), v_des)
        v = np.clip(v_des, self.v - a * dt, self.v + a * dt)
        v = np.clip(v, -self.v_max, self.v_max)
        q_new = self.q + v * dt
        # Settle exactly on the final point once it is closer than what one step of the
        # smallest speed change would cover (keeps the last speed change within a_max * dt).
        settle = ((np.abs(q_end - self.q) <= 0.5 * a * dt * dt) & (np.abs(self.v) <= 0.5 * a * dt)
                  & (self._t >= self._times[-1]))
        q_new = np.where(settle, q_end, q_new)
        self.v = (q_new - self.q) / dt
        self.q = q_new
        if self._t >= self._times[-1] and np.all(settle | (self.q == q_end)):
            self.active = False

    @property
    def moving(self) -> bool:
        return bool(np.any(np.abs(self.v) > 1e-6))
