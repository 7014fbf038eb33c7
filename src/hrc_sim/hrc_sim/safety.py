"""Speed and separation monitoring (ISO/TS 15066) for the arm: a pure numpy core, no rclpy.

The world calls `SafetyMonitor.update` every step, before it moves the arm. The monitor
returns a speed scale sigma in [0, 1] that the world's trajectory tracker applies as a
*time scaling* of the commanded trajectory (the reference clock runs at sigma and the joint
speed limits shrink by sigma), so the path stays the one that was commanded: 1 is free
motion, 0 < sigma < 1 a slow-down, 0 a protective stop. sigma falls no faster than the
joint acceleration limits allow for the commanded joint speeds, so a stop decelerates
within the limits; it rises again only with `hysteresis` metres of extra separation.

Protective separation distance (ISO/TS 15066:2016, 5.5.4.2.3, eq. 1), for each arm capsule
l and hand m, with the arm moving at sigma times its nominal (commanded) joint velocity vn:

    S_p(sigma) = S_h + S_r + S_s + C + Z_d + Z_r
    S_h = v_h (T_r + T_s)             the hand's travel while the robot reacts and stops
    S_r = v_r T_r                     the robot's travel toward the hand while it reacts
    S_s = v_r T_s / 2                 its travel during the (symmetric) stop
    T_s = sigma T_s1 + T_j            stopping time along the path at the joint limits:
                                      T_s1 = max_j |vn_j| / a_j, T_j = max_j a_j / j_j the
                                      jerk ramps (the tracker is jerk-limited); below the
                                      ramp's speed (sigma T_s1 < T_j) 2 sqrt(sigma T_s1 T_j)
    v_r = sigma * (directed speed of capsule l toward hand m at vn, >= 0)
    v_h = max(K, |measured hand velocity|), K = 2.0 m/s (ISO 13855, approach near the hazard)

so above the ramp's speed S_p(sigma) = c + b sigma + a sigma^2 with c = v_h (T_r + T_j) + C +
Z_d + Z_r (+ v_h times the age of a stale hand sample), b = v_h T_s1 + v_r1 (T_r + T_j / 2),
a = v_r1 T_s1 / 2 (the 1 subscripts at sigma = 1); at rest S_p(0) = v_h T_r + C + Z_d + Z_r,
and S_p grows monotonically in sigma (`SeparationTerms`). The largest admissible sigma for a separation d (arm surface to hand surface,
the same clearance the world counts separation violations with: hrc_prm's capsules and the
hand sphere) is the root of S_p(sigma) = d, 0 when d <= S_p(0); the scale is the minimum over
all capsule-hand pairs (arrays are (hands M, capsules L)). Values and their sources: docs/SAFETY.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FREE, REDUCED, STOPPED = "free", "reduced", "stopped"


@dataclass(frozen=True)
class SafetyParams:
    """Options of the speed and separation monitor (SI units)."""
    enabled: bool = True
    human_speed: float = 2.0         # K, m/s: ISO 13855 hand approach speed (S <= 0.5 m)
    reaction_time: float = 0.1       # T_r, s: sensing + transport + one control step
    intrusion: float = 0.0           # C, m: the hand sphere already bounds the hand
    human_uncertainty: float = 0.02  # Z_d, m: hand position uncertainty
    robot_uncertainty: float = 0.01  # Z_r, m: arm position / tracking uncertainty
    hysteresis: float = 0.05         # m of extra separation before speeding up / resuming
    # s: a hand sample older than this widens Z_d by v_h * (age - this); 0 = off (the
    # headless runner moves the hands every step; the world node turns it on)
    stale_hand_after: float = 0.0
    use_measured_hand_speed: bool = True  # v_h = max(K, measured speed)

    def validated(self) -> "SafetyParams":
        for name in ("human_speed", "reaction_time", "intrusion", "human_uncertainty",
                     "robot_uncertainty", "hysteresis", "stale_hand_after"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"SafetyParams.{name} must be finite and >= 0, got {v!r}")
        return self


@dataclass
class MonitorDecision:
    """What the monitor decided this step."""
    scale: float                 # speed scale to apply now
    target: float                # where the scale is heading
    state: str                   # FREE / REDUCED / STOPPED
    transition: str | None       # "speed_reduction" | "protective_stop" | "resume" | None
    separation: float            # m, smallest arm-hand clearance
    required: float              # m, S_p at the current scale for the closest pair
    agent: str                   # the hand that binds ("" if none)


def admissible_scale(d, c, b, a):
    """Largest sigma in [0, 1] with c + b sigma + a sigma^2 <= d (elementwise, numpy)."""
    d, c, b, a = (np.asarray(x, dtype=float) for x in (d, c, b, a))
    room = d - c
    disc = np.sqrt(np.maximum(b * b + 4.0 * a * np.maximum(room, 0.0), 0.0))
    den = b + disc
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 1e-12, 2.0 * np.maximum(room, 0.0) / np.where(den > 1e-12, den, 1.0),
                     np.inf)
    s = np.where(room <= 0.0, 0.0, s)
    return np.clip(s, 0.0, 1.0)


@dataclass
class SeparationTerms:
    """S_p(sigma) for every hand-capsule pair (M, L), the jerk ramps included."""
    c0: np.ndarray        # S_p at rest: v_h (T_r + stale) + C + Z_d + Z_r
    v_h: np.ndarray       # (M, 1) hand speed
    v_r: np.ndarray       # directed arm speed toward the hand at sigma = 1
    T_s1: float           # stopping time at sigma = 1 without the ramps
    T_j: float            # the jerk ramps' delay
    T_r: float
    d: np.ndarray         # clearances

    def stop_time(self, sigma):
        x = np.asarray(sigma, dtype=float) * self.T_s1
        return np.where(x >= self.T_j, x + self.T_j, 2.0 * np.sqrt(np.maximum(x * self.T_j, 0.0)))

    def at(self, sigma):
        """S_p at speed scale sigma (scalar or (M, L))."""
        t_s = self.stop_time(sigma)
        return self.c0 + self.v_h * t_s + np.asarray(sigma, float) * self.v_r * (self.T_r + 0.5 * t_s)

    def quadratic(self):
        """c, b, a of S_p above the ramp's speed."""
        c = self.c0 + self.v_h * self.T_j
        b = self.v_h * self.T_s1 + self.v_r * (self.T_r + 0.5 * self.T_j)
        a = 0.5 * self.v_r * self.T_s1 + np.zeros_like(self.d)
        return c + np.zeros_like(self.d), b + np.zeros_like(self.d), a

    def admissible(self, d):
        """The largest sigma in [0, 1] with S_p(sigma) <= d, per pair."""
        d = np.asarray(d, dtype=float) + np.zeros_like(self.d)
        s = admissible_scale(d, *self.quadratic())
        ramp = self.T_j / self.T_s1 if self.T_s1 > 0 else math.inf
        low = (s < ramp) & (self.c0 + np.zeros_like(d) < d)
        if np.any(low):   # below the ramp's speed S_p is not the quadratic: bisect (monotone)
            top = np.full_like(d, min(ramp, 1.0))
            lo, hi = np.zeros_like(d), top.copy()
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                ok = self.at(mid) <= d
                lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
            s = np.where(low, np.where(self.at(top) <= d, top, lo), s)
        return np.where(self.c0 + np.zeros_like(d) >= d, 0.0, s)


class SafetyMonitor:
    """Speed and separation monitoring for one robot (hrc_prm RobotModel) and its hands."""

    def __init__(self, robot, hand_radius: float, params: SafetyParams | None = None,
                 fd_step: float = 1e-3):
        self.robot = robot
        self.params = (params or SafetyParams()).validated()
        self.hand_radius = float(hand_radius)
        self.a_max = np.asarray(robot.acceleration_limits, dtype=float)
        self.v_max = np.asarray(robot.velocity_limits, dtype=float)
        jerk = getattr(robot, "jerk_limits", None)
        self.jerk_delay = 0.0 if jerk is None else float(np.max(self.a_max / np.asarray(jerk, float)))
        self.radii = np.asarray(robot.capsule_radii, dtype=float)
        self.fd_step = float(fd_step)
        self.scale = 1.0
        self.target = 1.0
        self.state = FREE
        self.interventions = {"speed_reduction": 0, "protective_stop": 0, "resume": 0}
        self.last: MonitorDecision | None = None

    # -- the formula ---------------------------------------------------------------------
    def geometry(self, q, vn):
        """Capsule end points at q and their velocities at joint velocity vn: (L, 3) x 4.

        One batched hrc_prm forward kinematics call (q and q + h vn; rigid segments, so
        the velocity of any point of a capsule interpolates its end points' velocities).
        """
        q = np.asarray(q, dtype=float).reshape(6)
        vn = np.asarray(vn, dtype=float).reshape(6)
        h = self.fd_step
        A, B, _ = self.robot.link_capsules(np.stack([q, q + h * vn]))
        return A[0], B[0], (A[1] - A[0]) / h, (B[1] - B[0]) / h

    def separation_terms(self, a0, b0, va, vb, vn, hands, hand_velocities=None,
                         hand_ages=None) -> SeparationTerms:
        """S_p(sigma) and the clearances d of every hand-capsule pair (M, L)."""
        p = self.params
        H = np.asarray(hands, dtype=float).reshape(-1, 3)
        M = H.shape[0]
        v_h = np.full(M, p.human_speed)
        if p.use_measured_hand_speed and hand_velocities is not None:
            hv = np.linalg.norm(np.asarray(hand_velocities, float).reshape(-1, 3), axis=1)
            v_h = np.maximum(v_h, np.where(np.isfinite(hv), hv, 0.0))
        stale = 0.0
        if hand_ages is not None and p.stale_hand_after > 0:
            stale = np.maximum(np.asarray(hand_ages, float).reshape(-1) - p.stale_hand_after, 0.0)
        seg = b0 - a0                                              # (L, 3)
        ss = np.maximum((seg * seg).sum(-1), 1e-18)
        rel = H[:, None, :] - a0[None]                             # (M, L, 3)
        t = np.clip((rel * seg).sum(-1) / ss, 0.0, 1.0)            # (M, L)
        # directed speed toward the hand at the closest point and at both ends
        P = a0[None] + t[..., None] * seg                          # (M, L, 3)
        diff = H[:, None, :] - P
        dist = np.sqrt((diff * diff).sum(-1))                      # (M, L)
        vP = va[None] + t[..., None] * (vb - va)[None]
        relb = H[:, None, :] - b0[None]
        v_r = np.maximum.reduce([
            (vP * diff).sum(-1) / np.maximum(dist, 1e-12),
            (va[None] * rel).sum(-1) / np.maximum(np.sqrt((rel * rel).sum(-1)), 1e-12),
            (vb[None] * relb).sum(-1) / np.maximum(np.sqrt((relb * relb).sum(-1)), 1e-12),
            np.zeros_like(dist)])
        d = dist - self.radii[None, :] - self.hand_radius
        T_s1 = float(np.max(np.abs(vn) / self.a_max))
        c0 = (v_h * (p.reaction_time + stale) + p.intrusion + p.human_uncertainty
              + p.robot_uncertainty)[:, None] + np.zeros_like(d)
        return SeparationTerms(c0, v_h[:, None], v_r, T_s1,
                               self.jerk_delay if T_s1 > 0 else 0.0, p.reaction_time, d)

    def terms_from(self, a0, b0, va, vb, vn, hands, hand_velocities=None, hand_ages=None):
        """c, b, a of S_p(sigma) = c + b sigma + a sigma^2 above the ramp's speed, and the
        clearances d: (M, L)."""
        t = self.separation_terms(a0, b0, va, vb, vn, hands, hand_velocities, hand_ages)
        return (*t.quadratic(), t.d)

    def terms(self, q, vn, hands, hand_velocities=None, hand_ages=None):
        """c, b, a, d (M, L) for an arm state and its commanded joint velocity vn."""
        return self.terms_from(*self.geometry(q, vn), vn, hands, hand_velocities, hand_ages)

    def protective_distance(self, q, vn, hands, scale=1.0, hand_velocities=None,
                            hand_ages=None):
        """S_p (M, L) at a speed scale, and the clearances d (M, L)."""
        t = self.separation_terms(*self.geometry(q, vn), vn, hands, hand_velocities, hand_ages)
        return t.at(scale), t.d

    # -- the state machine ---------------------------------------------------------------
    def update(self, q, qdot, vn, hands, hand_ids, dt, hand_velocities=None,
               hand_ages=None, geometry=None) -> MonitorDecision:
        """One step: the scale to apply for the next dt and the transition (if any).

        vn is the commanded (unscaled) joint velocity; with no commanded motion and the arm
        at rest the monitor keeps its state (a standing arm is not an intervention).
        """
        vn = np.asarray(vn, dtype=float).reshape(6)
        qdot = np.asarray(qdot, dtype=float).reshape(6)
        if not self.params.enabled or len(hand_ids) == 0:
            self.scale = self.target = 1.0
            self.state = FREE
            self.last = MonitorDecision(1.0, 1.0, FREE, None, math.inf, 0.0, "")
            return self.last
        idle = not np.any(vn) and not np.any(np.abs(qdot) > 1e-9)
        if idle:  # nothing commanded, arm at rest: no intervention starts or ends

            self.last = MonitorDecision(self.scale, self.target, self.state, None, math.nan, 0.0, "")
            return self.last
        geo = geometry if geometry is not None else self.geometry(q, vn)
        terms = self.separation_terms(*geo, vn, hands, hand_velocities, hand_ages)
        d = terms.d
        down = terms.admissible(d)
        up = terms.admissible(d - self.params.hysteresis)
        k = int(np.argmin(down))
        s_down, s_up = float(down.min()), float(up.min())
        if s_down < self.target:
            self.target = s_down
            # a reduction acts from the speed the arm actually has (it may still be
            # accelerating): the scale never stays above the arm's own fraction of vn
            moving = np.abs(vn) > 1e-9
            if np.any(moving):
                actual = float(np.max(np.abs(qdot[moving]) / np.abs(vn[moving])))
                self.scale = min(self.scale, max(actual, self.target))
        elif s_up > self.target:
            self.target = s_up
        # follow the target: down as fast as the joint limits allow at the commanded speed
        ratio = np.abs(vn) / self.a_max
        rate = 1.0 / float(ratio.max()) if ratio.max() > 0 else math.inf
        if self.target < self.scale:
            self.scale = max(self.target, self.scale - rate * dt)
        else:
            self.scale = min(self.target, self.scale + rate * dt)
        new_state = FREE if self.target >= 1.0 else (STOPPED if self.target <= 0.0 else REDUCED)
        transition = None
        if new_state != self.state:
            if new_state == STOPPED:
                transition = "protective_stop"
            elif new_state == REDUCED and self.state == FREE:
                transition = "speed_reduction"
            else:
                transition = "resume"
            self.interventions[transition] += 1
            self.state = new_state
        m_idx, l_idx = np.unravel_index(k, d.shape)
        sep = float(d.min())
        req = float(terms.at(self.scale)[m_idx, l_idx])
        self.last = MonitorDecision(self.scale, self.target, self.state, transition, sep, req,
                             str(hand_ids[m_idx]))
        return self.last
