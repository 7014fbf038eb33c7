"""Which goal is a hand reaching for: MaxEnt inverse optimal control (paper, section III-E).

For one hand with reach start p_0 and latest point p_t, and goal positions g in G,

    P(g | xi_{p0->pt}) = prior(g) exp(-beta C(g)) / Z,
    C(g) = sum_i |x_i - x_{i-1}| + |g - p_t| - |g - p_0|.

The travelled length sum_i |x_i - x_{i-1}| is the same for every goal, so it cancels in Z:
the posterior depends only on the goal-dependent part d_t(g) - d_0(g), which stays bounded by
2 |p_t - p_0| however long the hand has moved. `cost()` still returns the paper's full C.
Normalisation is a log-sum-exp, so far goals and large beta cannot underflow to 0/0.

Pure Python + numpy (no rclpy): the node, the evaluation and the planner call the same code.
Each update costs O(|G|): one distance per goal plus O(1) bookkeeping for the reset rules.

Rules for what a real table brings (each documented in the README):
  * goals removed: they leave G and the rest is renormalised; if the removed goal was within
    `grasp_radius_m` of the hand (the hand took it) or was the most likely goal (the hand's
    target vanished, it will retarget), the reach restarts at the current point;
  * goals added / moved: their d_0 is computed from the current p_0 (they start from the prior);
  * new reach: p_0 is reset (and the belief returns to the prior) after a grasp; when the
    hand has been still (steps slower than `rest_speed`) for `rest_time_s`, at the rest point
    (e.g. at a drop-off: the next motion starts from there); when it turns around (a moving
    step whose cosine with the reach direction p_{t-1} - p_0 is below `turn_cos`, p_0 := the
    turning point p_{t-1}); and after a gap in the data longer than `stale_timeout_s`;
  * hand at rest: still points are used (they carry no motion, so the belief barely moves);
    rest only matters for the reset above;
  * noise: the belief uses only p_0 and p_t, so position noise enters once (it does not
    accumulate along the path); the one-step rest/turn tests rely on a reaching step (~5 cm
    at 0.5 m/s, 10 Hz) being long against the per-step noise (~3 mm for hrc_sim's default);
    and with `adapt_to_noise` beta is scaled by (noise_ref / sigma)^2, sigma the hand's noise
    estimated online from consecutive steps (the ML beta scales as 1/sigma^2);
  * prior: uniform unless weights are given per goal id (unknown ids weigh 1);
  * stale hand: `decayed(age)` mixes the last belief with the prior, weight
    w = exp(-(age - timeout)/tau) on the belief, so it slides to the prior as w -> 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Iterable, Mapping, Sequence

import numpy as np

# Fitted by maximum likelihood on simulated reaches (`calibrate_belief`, see the README); the
# node's default in config/belief_tracker.yaml is the same number (a test checks it).
DEFAULT_BETA = 4900.0

# -E[ln(chi2_3 / 3)] = -(digamma(3/2) + ln(2/3)): turns a mean of log samples into ln sigma^2.
_LOG_CHI2_3_BIAS = 0.3689

# Coordinates beyond this (m) are rejected: far beyond any table, and squares stay finite.
MAX_ABS_COORD = 1e6

RESET_REASONS = ("start", "grasp", "target_removed", "rest", "turn", "gap", "manual")


@dataclass(frozen=True)
class InferenceParams:
    """Tuning of the estimator and of its reset rules (SI units)."""

    beta: float = DEFAULT_BETA          # rationality, 1/m: how sharp the belief is
    rest_speed: float = 0.15            # m/s: a step slower than this is "still"
    rest_time_s: float = 0.1            # still this long => new reach (at the rest point)
    turn_cos: float = 0.0               # cos(velocity, reach direction) below this => turned around
    min_reach_m: float = 0.05           # the turn test needs a reach at least this long
    grasp_radius_m: float = 0.15        # a removed goal this close to the last point was grasped
    stale_timeout_s: float = 0.5        # silence longer than this: stale (decay) / new reach
    decay_tau_s: float = 1.0            # time constant of the decay toward the prior
    adapt_to_noise: bool = True         # scale beta by (noise_ref / estimated hand noise)^2
    noise_ref: float = 0.01             # m/sqrt(s): the hand noise beta was fitted at
    noise_gain: float = 0.05            # weight of one sample in the running noise estimate

    def __post_init__(self):
        for name in ("beta", "rest_speed", "rest_time_s", "min_reach_m",
                     "grasp_radius_m", "stale_timeout_s", "decay_tau_s", "noise_ref",
                     "noise_gain"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"InferenceParams.{name} must be finite and >= 0, got {value}")
        if not (math.isfinite(self.turn_cos) and -1.0 <= self.turn_cos <= 1.0):
            raise ValueError(f"InferenceParams.turn_cos must be in [-1, 1], got {self.turn_cos}")
        if self.decay_tau_s <= 0.0 or self.noise_ref <= 0.0 or not 0.0 < self.noise_gain <= 1.0:
            raise ValueError("InferenceParams: decay_tau_s and noise_ref must be > 0, "
                             "noise_gain in (0, 1]")

    def with_(self, **changes) -> "InferenceParams":
        return replace(self, **changes)


def _log_normalise(logits: np.ndarray) -> np.ndarray:
    """Probabilities from unnormalised log-weights by log-sum-exp (no underflow, no 0/0)."""
    if logits.size == 0:
        return logits.copy()
    e = np.exp(logits - logits.max())
    return e / e.sum()


class GoalInference:
    """Goal belief of one hand; feed it hand points with `update` and the goal set with `set_goals`."""

    def __init__(self, params: InferenceParams | None = None,
                 goal_ids: Sequence[str] = (), goals: np.ndarray | Sequence = (),
                 prior: Mapping[str, float] | None = None):
        self.params = params or InferenceParams()
        self._prior_weights: dict[str, float] = {}
        self.goal_ids: list[str] = []
        self._goals = np.zeros((0, 3))
        self._log_prior = np.zeros(0)
        self._d0 = np.zeros(0)
        self._excess = np.zeros(0)        # d_t - d_0 per goal
        self._probs = np.zeros(0)
        self.p0: np.ndarray | None = None
        self.p_last: np.ndarray | None = None
        self.t_last: float | None = None
        self.reach_start_t: float | None = None
        self.points_in_reach = 0
        self.path_length = 0.0            # travelled length of the current reach (the paper's sum)
        self.last_reset_reason = ""
        self.reset_counts = {r: 0 for r in RESET_REASONS}
        self._rest_since: float | None = None
        self._rest_restarted = False
        self._noise_var = self.params.noise_ref ** 2    # running estimate, (m/sqrt(s))^2
        self._noise_samples = 0
        self._prev_step: tuple | None = None            # (dt, sx, sy, sz) of the last moving step
        self._beta = self.params.beta                   # effective beta
        if prior:
            self.set_prior(prior)
        self.set_goals(goal_ids, goals)

    # -- configuration -----------------------------------------------------------------------
    def set_prior(self, weights: Mapping[str, float] | None) -> None:
        """Prior weight per goal id (need not sum to 1; ids not given weigh 1). None: uniform."""
        clean: dict[str, float] = {}
        for gid, w in (weights or {}).items():
            w = float(w)
            if not (math.isfinite(w) and w > 0.0):
                raise ValueError(f"prior weight of {gid!r} must be finite and > 0, got {w}")
            clean[str(gid)] = w
        self._prior_weights = clean
        self._rebuild_prior()
        self._recompute()

    def _rebuild_prior(self) -> None:
        w = np.array([self._prior_weights.get(g, 1.0) for g in self.goal_ids], dtype=float)
        self._log_prior = np.log(w / w.sum()) if w.size else w

    def set_goals(self, goal_ids: Sequence[str], goals: np.ndarray | Sequence) -> list[str]:
        """Replace the goal set (ids and positions). Returns the ids that were removed.

        Removal renormalises over the rest; a removed goal near the hand or the current most
        likely goal restarts the reach at the hand's last point (see the module docstring).
        """
        ids = [str(g) for g in goal_ids]
        pos = np.asarray(goals, dtype=float).reshape(len(ids), 3) if ids else np.zeros((0, 3))
        if len(set(ids)) != len(ids):
            raise ValueError("goal ids must be unique")
        if not np.all(np.isfinite(pos)) or (pos.size and np.abs(pos).max() > MAX_ABS_COORD):
            raise ValueError(f"goal positions must be finite and within {MAX_ABS_COORD:g} m")
        new = set(ids)
        removed = [g for g in self.goal_ids if g not in new]
        restart = None
        if removed and self.p_last is not None:
            best = self.goal_ids[int(np.argmax(self._probs))] if self._probs.size else None
            for gid in removed:
                i = self.goal_ids.index(gid)
                if np.linalg.norm(self._goals[i] - self.p_last) <= self.params.grasp_radius_m:
                    restart = "grasp"
                    break
                if gid == best and self._probs.size > 1:
                    restart = "target_removed"
        self.goal_ids = ids
        self._goals = pos
        self._rebuild_prior()
        if restart is not None:
            self._start_reach(self.t_last, self.p_last, restart)
        else:
            self._d0 = self._dist(self.p0) if self.p0 is not None else np.zeros(len(ids))
            self._recompute()
        return removed

    # -- the estimator -----------------------------------------------------------------------
    def _dist(self, p: np.ndarray) -> np.ndarray:
        diff = self._goals - p
        return np.sqrt(np.einsum("ij,ij->i", diff, diff))

    def _recompute(self) -> None:
        if self.p_last is None or self._goals.shape[0] == 0:
            self._excess = np.zeros(len(self.goal_ids))
        else:
            self._excess = self._dist(self.p_last) - self._d0
        self._probs = _log_normalise(self._log_prior - self._beta * self._excess)

    def _start_reach(self, t: float | None, p: np.ndarray | None, reason: str) -> None:
        self.p0 = None if p is None else np.array(p, dtype=float)
        self.reach_start_t = t
        self.points_in_reach = 1 if p is not None else 0
        self.path_length = 0.0
        self.last_reset_reason = reason
        self.reset_counts[reason] = self.reset_counts.get(reason, 0) + 1
        self._d0 = self._dist(self.p0) if p is not None else np.zeros(len(self.goal_ids))
        self._excess = np.zeros(len(self.goal_ids))
        self._probs = _log_normalise(self._log_prior.copy())
        self._rest_since, self._rest_restarted = None, False

    def reset(self, reason: str = "manual") -> None:
        """Start a new reach at the last point (e.g. on an external event)."""
        self._start_reach(self.t_last, self.p_last, reason)

    def update(self, t: float, p: Sequence[float]) -> np.ndarray:
        """Add hand point p (m, world) at time t (s, increasing); returns the probabilities.

        Raises ValueError for non-finite input or a time not after the previous one: callers
        (the node) filter those first and count them.
        """
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        t = float(t)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z) and math.isfinite(t)):
            raise ValueError("hand point and time must be finite")
        if max(abs(x), abs(y), abs(z)) > MAX_ABS_COORD:
            raise ValueError(f"hand point beyond {MAX_ABS_COORD:g} m")
        prm = self.params
        t_prev = self.t_last
        if t_prev is not None and t <= t_prev:
            raise ValueError(f"time {t} is not after the previous point's {t_prev}")
        pt = np.array((x, y, z))
        if t_prev is None:
            self.t_last, self.p_last = t, pt
            self._start_reach(t, pt, "start")
            return self._probs
        if t - t_prev > prm.stale_timeout_s:
            self.t_last, self.p_last = t, pt
            self._start_reach(t, pt, "gap")
            return self._probs
        qx, qy, qz = self.p_last.tolist()
        self.path_length += math.sqrt((x - qx) ** 2 + (y - qy) ** 2 + (z - qz) ** 2)
        self.t_last, self.p_last = t, pt
        self.points_in_reach += 1
        if self._motion_reset(t, x, y, z, t_prev, qx, qy, qz) is not None:
            self._prev_step = None
            return self._probs
        if prm.adapt_to_noise:
            self._track_noise(t - t_prev, x - qx, y - qy, z - qz)
        self._excess = self._dist(pt) - self._d0
        self._probs = _log_normalise(self._log_prior - self._beta * self._excess)
        return self._probs

    def _track_noise(self, dt: float, sx: float, sy: float, sz: float) -> None:
        """Running estimate of the hand's noise from consecutive moving steps.

        For a straight reach with Wiener noise of intensity sigma, two consecutive steps
        differ by the difference of two noise increments: E|s_k - s_{k-1}|^2 =
        3 sigma^2 (dt_k + dt_{k-1}). The ML beta scales as 1/sigma^2 (the spread of
        |g - p_t| - |g - p_0| among equally good goals grows with sigma^2), so beta is
        scaled by (noise_ref / sigma)^2, clamped to [1/400, 4]. The running mean is taken of
        log(sample) (plus the chi-square(3) bias, 0.3689), so that one turn or stop moves it
        only by a bounded amount; still steps are skipped (a resting hand carries no
        information about its noise while moving).
        """
        prm = self.params
        if math.sqrt(sx * sx + sy * sy + sz * sz) < prm.rest_speed * dt:
            self._prev_step = None
            return
        prev = self._prev_step
        self._prev_step = (dt, sx, sy, sz)
        if prev is None:
            return
        pdt, px, py, pz = prev
        sample = ((sx - px) ** 2 + (sy - py) ** 2 + (sz - pz) ** 2) / (3.0 * (dt + pdt))
        self._noise_samples += 1        # the reference counts as one sample: 1/n gain first
        gain = max(prm.noise_gain, 1.0 / (self._noise_samples + 1))
        log_var = math.log(self._noise_var)
        log_var += gain * (math.log(max(sample, 1e-12)) + _LOG_CHI2_3_BIAS - log_var)
        self._noise_var = var = math.exp(log_var)
        self._beta = prm.beta * min(max(prm.noise_ref ** 2 / var, 1.0 / 400.0), 4.0)

    def _motion_reset(self, t: float, x: float, y: float, z: float, t_prev: float,
                      qx: float, qy: float, qz: float) -> str | None:
        """Rest and turn-around rules on the latest step (q -> p); resets p_0 if one fires.

        Both act on one step so they react at once: a step at reaching speed (~5 cm at 10 Hz)
        is much longer than the hand's per-step noise.
        """
        prm = self.params
        sx, sy, sz = x - qx, y - qy, z - qz
        slen = math.sqrt(sx * sx + sy * sy + sz * sz)
        if slen < prm.rest_speed * (t - t_prev):
            # Still. Once still for rest_time_s the hand is going nowhere: restart the reach
            # here (belief back to the prior), once per rest.
            if self._rest_since is None:
                self._rest_since, self._rest_restarted = t_prev, False
            if not self._rest_restarted and t - self._rest_since >= prm.rest_time_s - 1e-9:
                rest_since = self._rest_since
                self._start_reach(t, np.array((x, y, z)), "rest")
                self._rest_since, self._rest_restarted = rest_since, True
                return "rest"
            return None
        self._rest_since, self._rest_restarted = None, False
        px, py, pz = self.p0
        dx, dy, dz = qx - px, qy - py, qz - pz
        reach = math.sqrt(dx * dx + dy * dy + dz * dz)
        if reach >= prm.min_reach_m and (dx * sx + dy * sy + dz * sz) < prm.turn_cos * reach * slen:
            # Turned around: the previous point is the turning point and the new p_0.
            self._start_reach(t_prev, np.array((qx, qy, qz)), "turn")
            self.points_in_reach = 2
            self.path_length = slen
            self._recompute()
            return "turn"
        return None

    # -- reading the belief ------------------------------------------------------------------
    @property
    def probabilities(self) -> np.ndarray:
        """Current probabilities, in the order of `goal_ids` (a copy)."""
        return self._probs.copy()

    @property
    def goals(self) -> np.ndarray:
        return self._goals.copy()

    def belief(self) -> dict[str, float]:
        return dict(zip(self.goal_ids, self._probs.tolist()))

    def most_likely(self) -> str | None:
        return self.goal_ids[int(np.argmax(self._probs))] if self.goal_ids else None

    @property
    def beta_effective(self) -> float:
        """The beta in use: params.beta, scaled to the estimated hand noise if adapting."""
        return self._beta

    @property
    def noise_estimate(self) -> float:
        """Estimated hand noise intensity, m/sqrt(s) (noise_ref until the hand has moved)."""
        return math.sqrt(self._noise_var)

    def cost(self) -> np.ndarray:
        """The paper's C per goal: travelled length + |g - p_t| - |g - p_0| (metres)."""
        return self.path_length + self._excess

    def staleness_weight(self, age_s: float) -> float:
        """Weight of the last fresh belief after `age_s` seconds without a point (1 = fresh)."""
        over = age_s - self.params.stale_timeout_s
        return 1.0 if over <= 0.0 else math.exp(-over / self.params.decay_tau_s)

    def decayed(self, age_s: float) -> tuple[np.ndarray, bool]:
        """(probabilities, stale) after `age_s` seconds of silence.

        Stale beliefs are the mixture w * belief + (1 - w) * prior: after one decay_tau_s past
        the timeout 37% of the evidence is left, whatever beta is (tempering the exponent
        instead would take beta-dependent ages to forget a sharp belief).
        """
        w = self.staleness_weight(age_s)
        if w >= 1.0:
            return self._probs.copy(), False
        prior = np.exp(self._log_prior) if self._log_prior.size else self._log_prior
        return w * self._probs + (1.0 - w) * prior, True


class HumanBeliefs:
    """One `GoalInference` per human over a shared goal set (the scene's remaining cans)."""

    def __init__(self, human_ids: Iterable[str], params: InferenceParams | None = None,
                 prior: Mapping[str, float] | None = None):
        self.params = params or InferenceParams()
        self.humans: dict[str, GoalInference] = {
            h: GoalInference(self.params, prior=prior) for h in human_ids}

    def set_goals(self, goal_ids: Sequence[str], goals) -> None:
        for est in self.humans.values():
            est.set_goals(goal_ids, goals)

    def update(self, human_id: str, t: float, p: Sequence[float]) -> np.ndarray:
        return self.humans[human_id].update(t, p)

    def __getitem__(self, human_id: str) -> GoalInference:
        return self.humans[human_id]
