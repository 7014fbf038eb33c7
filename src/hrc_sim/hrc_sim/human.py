"""The simulated human of the paper (section IV): one hand that clears cans in random order.

Pure Python (numpy), no rclpy: the human node and the headless experiment runner both step
it. The hand moves in a straight line toward a randomly chosen remaining can at a set speed,
perturbed by Gaussian noise, lingers to grasp once within the grasp distance, carries the can
to its drop-off point, pauses, and picks the next can. It never looks at the robot. When its
target disappears before it arrives (the robot took it) it picks another. An erratic mode
switches goals mid-reach with a given probability per reach (for robustness tests).
A second reach model, different from the planner's straight line at constant speed
(`motion="minjerk"`): each reach is a minimum-jerk motion (bell-shaped speed profile, peak
1.875 times the mean `speed`) along a curve bowed sideways by `curvature` times the reach
length, and with `hesitate_prob` the hand stops part-way, doubles back 0.15 m, and goes on.
Several hands are several models with seeds derived from one episode seed.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, replace
from typing import Iterable, Mapping, Sequence

import numpy as np

from hrc_sim.reaction import STILL_SPEED, ArmView, ReactionParams, claimed, detour, speed_factor, \
    target_blocked

# Phases, numerically equal to hrc_msgs/HumanGoal's constants so nodes copy them straight.
REACH = 0
GRASP = 1
CARRY = 2
IDLE = 3
PHASE_NAMES = {REACH: "reach", GRASP: "grasp", CARRY: "carry", IDLE: "idle"}


@dataclass(frozen=True)
class HumanParams:
    """Behaviour options of one simulated hand (SI units).

    noise is the standard deviation of a Wiener increment (m per sqrt(s)), so the hand's
    wobble does not depend on the step size; pauses are in seconds.
    """
    speed: float = 0.5               # m/s along the straight line
    noise: float = 0.01              # m/sqrt(s), isotropic Gaussian
    linger: float = 0.4              # s held at the can to grasp it
    drop_pause: float = 0.2          # s held at the drop-off before the next reach
    start_delay: float = 0.0         # s idle before the first reach
    erratic_switch_prob: float = 0.0  # probability that a reach switches goal half-way
    grasp_distance: float = 0.05     # m: arrival at a can (use the scenario's D_g)
    dropoff_tolerance: float = 0.02  # m: arrival at the drop-off
    motion: str = "straight"         # reach model: "straight" (the paper's) or "minjerk"
    curvature: float = 0.25          # minjerk: sideways bow as a fraction of the reach length
    hesitate_prob: float = 0.0       # minjerk: probability a reach stops and doubles back

    def validated(self) -> "HumanParams":
        if self.motion not in ("straight", "minjerk"):
            raise ValueError(f"HumanParams.motion must be 'straight' or 'minjerk', got "
                             f"{self.motion!r}")
        for name in ("curvature", "hesitate_prob"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"HumanParams.{name} must be finite and >= 0, got {v!r}")
        if self.hesitate_prob > 1:
            raise ValueError("HumanParams.hesitate_prob must be <= 1")
        for name in ("speed", "noise", "linger", "drop_pause", "start_delay",
                     "erratic_switch_prob", "grasp_distance", "dropoff_tolerance"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"HumanParams.{name} must be finite and >= 0, got {v!r}")
        if self.speed <= 0:
            raise ValueError(f"HumanParams.speed must be > 0, got {self.speed!r}")
        if self.erratic_switch_prob > 1:
            raise ValueError(f"HumanParams.erratic_switch_prob must be <= 1, got "
                             f"{self.erratic_switch_prob!r}")
        if self.grasp_distance <= 0:
            raise ValueError("HumanParams.grasp_distance must be > 0")
        return self


# How people move, as HumanParams overrides (also the human node's parameters, config/human.yaml).
# The planner's model and the belief's calibration assume "nominal".
HUMAN_PRESETS: dict[str, dict] = {
    "nominal": {},
    # goal switches mid-reach: each reach (also a switched one) switches with p = 0.5
    "erratic": {"erratic_switch_prob": 0.5},
    # 2 m/s hands; the planner keeps its nominal 0.5 m/s model of them
    "fast": {"speed": 2.0},
    # curved minimum-jerk reaches (peak 1.875 x the mean speed) that hesitate and double back
    # in 30 % of the reaches
    "curved": {"motion": "minjerk", "curvature": 0.3, "hesitate_prob": 0.3},
}


def preset_params(name: str, base: HumanParams | None = None, **overrides) -> HumanParams:
    """HumanParams of preset `name` on top of `base` (default HumanParams()); overrides win."""
    if name not in HUMAN_PRESETS:
        raise ValueError(f"unknown human preset {name!r} (one of {', '.join(HUMAN_PRESETS)})")
    return replace(base or HumanParams(), **HUMAN_PRESETS[name], **overrides).validated()


def derive_seed(seed: int, index: int) -> int:
    """Independent, reproducible seed for hand `index` of an episode seeded with `seed`."""
    return int(np.random.SeedSequence([int(seed), 0x48616E64, int(index)]).generate_state(1)[0])


@dataclass(frozen=True)
class PreviewPoint:
    """A person's state at one step of HumanModel.preview."""
    position: np.ndarray    # (3,) hand point
    goal_id: str            # the can reached for or carried ("" none)
    phase: int              # REACH, GRASP, CARRY or IDLE
    timer: float            # s left of the current pause (GRASP, IDLE)
    taken: str              # the can grasped since the previous point ("" none)


class HumanModel:
    """One hand. Call `step(dt, remaining_ids, arm)` at any fixed or varying dt.

    goals maps every can id of the scenario to the point the hand reaches for (the can's
    grasp point). `remaining_ids` passed to step is the truth of the world: cans not in it
    are gone. A can that vanishes while the hand is within grasp_distance was taken by this
    hand (the world credits the first agent within D_g), otherwise by someone else. `arm`
    (an ArmView, optional) is what the person sees of the robot; `reaction` says how they
    react to it (hrc_sim.reaction; the default ignores the arm).
    """

    def __init__(self, human_id: str, start: Sequence[float], dropoff: Sequence[float],
                 goals: Mapping[str, Sequence[float]], params: HumanParams | None = None,
                 seed: int = 0, reaction: ReactionParams | None = None):
        self.human_id = str(human_id)
        self.params = (params or HumanParams()).validated()
        self.reaction = (reaction or ReactionParams()).validated()
        self.start = _point(start, "start")
        self.dropoff = _point(dropoff, "dropoff")
        self.goals = {str(k): _point(v, f"goal {k}") for k, v in goals.items()}
        self.seed = int(seed)
        # Separate streams: the order of goals does not depend on the noise or the step size.
        # (spawn(n)'s first children are spawn(n - 1)'s: adding a stream changes no other)
        goal_ss, noise_ss, shape_ss, react_ss = np.random.SeedSequence(self.seed).spawn(4)
        self._rng = np.random.default_rng(goal_ss)
        self._noise_rng = np.random.default_rng(noise_ss)
        self._shape_rng = np.random.default_rng(shape_ss)
        self._react_rng = np.random.default_rng(react_ss)
        self._arm: ArmView | None = None      # the arm as seen at this step (reacting only)
        self.waited_s = 0.0           # time stopped for the arm (reach or carry)
        self.slowed_s = 0.0           # time moving slower than its own speed for the arm
        self.rechosen = 0             # reaches given up for another can because of the arm
        self.avoided = 0              # choices that left out a can the arm was about to take
        self._waiting = 0.0           # the current wait, s
        self._go_ahead = False        # out of patience with a standing arm: reach past it
        self.last_drop_time = 0.0     # when the last can reached the drop-off, s
        self._segments: list = []   # minjerk: [(start, control, end, duration)], in order
        self._seg_time = 0.0
        self._offset = np.zeros(3)  # minjerk: accumulated noise
        self.position = self.start.copy()
        self.phase = IDLE
        self.goal_id = ""
        self.carrying = ""            # can id held (GRASP/CARRY), "" otherwise
        self.collected: list[str] = []  # cans this hand believes it took, in order
        self.switches = 0             # erratic goal switches so far
        self.retargets = 0            # targets lost to another agent
        self._timer = self.params.start_delay  # remaining pause (IDLE/GRASP) in s
        self._reach_origin = self.position.copy()
        self._switch_at: float | None = None    # fraction of the reach at which to switch
        self.time = 0.0

    # -- public --------------------------------------------------------------------------
    @property
    def phase_name(self) -> str:
        return PHASE_NAMES[self.phase]

    @property
    def pause_left(self) -> float:
        """Seconds left of the current rest (at the can, at the drop-off), 0 otherwise."""
        return max(self._timer, 0.0) if self.phase in (GRASP, IDLE) else 0.0

    def step(self, dt: float, remaining_ids: Iterable[str],
             arm: ArmView | None = None) -> np.ndarray:
        """Advance by dt seconds given the cans still on the table and (optionally) what the
        person sees of the arm; returns the hand point."""
        dt = float(dt)
        if not np.isfinite(dt) or dt < 0:
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        self._arm = arm if self.reaction.enabled else None
        remaining = [r for r in remaining_ids if r in self.goals]
        self.time += dt
        budget = dt
        # A step may cross phase boundaries (long dt, short pauses): spend the whole budget.
        for _ in range(8):
            if budget <= 1e-12:
                break
            budget = self._advance(budget, remaining)
        return self.position.copy()

    def state(self) -> dict:
        """A plain snapshot (for traces, tests and the true-goal topic)."""
        return {"human_id": self.human_id, "position": self.position.tolist(),
                "phase": self.phase_name, "goal_id": self.goal_id,
                "carrying": self.carrying, "collected": list(self.collected),
                "time": self.time}

    # -- internals -----------------------------------------------------------------------
    def _advance(self, budget: float, remaining: list[str]) -> float:
        p = self.params
        if self.phase == IDLE:
            if self._timer > 0:
                used = min(self._timer, budget)
                self._timer -= used
                return budget - used
            if not remaining:
                self.goal_id = ""
                return 0.0
            self._start_reach(remaining, exclude=None)
            return budget
        if self.phase == REACH:
            if self.goal_id not in remaining:
                if self._within_grasp():
                    self._grasped()   # the world removed it because this hand got there
                    return budget
                self.retargets += 1
                if not remaining:
                    self._to_idle(0.0)
                    return 0.0
                self._start_reach(remaining, exclude=self.goal_id)
                return budget
            if self._switch_at is not None and self._progress() >= self._switch_at:
                others = [r for r in remaining if r != self.goal_id]
                self._switch_at = None
                if others:
                    self.switches += 1
                    self._start_reach(others, exclude=None, allow_switch=True)
                    return budget
            target = self.goals[self.goal_id]
            factor = 1.0
            if self._arm is not None:
                factor = self._react_in_reach(target, budget, remaining)
                if factor is None:          # re-chose: go on with the new reach
                    return budget
                if factor == 0.0:
                    return 0.0
            if p.motion == "minjerk":
                if not self._segments:
                    self._plan_segments(target)
                budget = self._follow_segments(budget * factor) / factor
            else:
                budget = self._move_toward(target, budget * factor, p.grasp_distance) / factor
            # a minimum-jerk reach ends at rest on the goal
            if self._within_grasp() and (p.motion != "minjerk" or not self._segments):
                self._grasped()
            return budget
        if self.phase == GRASP:
            used = min(self._timer, budget)
            self._timer -= used
            if self._timer <= 0:
                self.phase = CARRY
            return budget - used
        if self.phase == CARRY:
            factor = 1.0
            if self._arm is not None:
                factor = self._slowing(budget, self.dropoff)
                if factor == 0.0:
                    return 0.0
            budget = self._move_toward(self.dropoff, budget * factor, p.dropoff_tolerance) / factor
            if np.linalg.norm(self.dropoff - self.position) <= p.dropoff_tolerance:
                self.collected.append(self.carrying)
                self.last_drop_time = self.time - budget
                self.carrying = ""
                self._to_idle(p.drop_pause)
            return budget
        raise AssertionError(f"unknown phase {self.phase}")

    def preview(self, dt: float, steps: int, remaining_ids: Iterable[str],
                every: int = 1) -> list["PreviewPoint"]:
        """This person's next `steps` steps of dt if the arm kept out of their way: a copy of
        them (random streams included, so the same noise and choices) stepped with the cans
        given, less the ones they take. One PreviewPoint per `every` steps. What a clairvoyant
        planner is told; exact for an oblivious person until the arm takes a can."""
        m = copy.deepcopy(self)
        remaining = [r for r in remaining_ids if r in m.goals]
        out, taken = [], ""
        for k in range(int(steps)):
            held = m.carrying
            m.step(dt, remaining)
            if m.phase == REACH and m.goal_id in remaining and m._within_grasp():
                remaining.remove(m.goal_id)   # as the world does: the can goes to this hand
            if m.carrying and m.carrying != held:
                taken = m.carrying
            if (k + 1) % every == 0:
                out.append(PreviewPoint(m.position.copy(), m.goal_id or m.carrying, m.phase,
                                        m.pause_left, taken))
                taken = ""
        return out

    def alone(self) -> "HumanModel":
        """A fresh copy of this person (same seed and parameters) who ignores any arm."""
        return HumanModel(self.human_id, self.start, self.dropoff, self.goals, self.params,
                          self.seed)

    def time_alone(self, cans: Sequence[str], dt: float = 0.02, max_time: float = 600.0) -> float:
        """How long this person takes to bring `cans`, in that order, to the drop-off with
        nobody else at the table (same seed: same noise). The counterfactual of time_lost."""
        m = self.alone()
        for cid in cans:
            while cid not in m.collected:
                if m.time > max_time:
                    return math.inf
                m.step(dt, [cid])
        return m.last_drop_time

    def time_lost(self, dt: float = 0.02) -> float:
        """This person's task time (to the last can at the drop-off) minus the time the same
        cans take them alone: the robot's cost to them (waiting, slowing, detours, reaches
        for cans the arm took)."""
        if not self.collected:
            return 0.0
        return self.last_drop_time - self.time_alone(self.collected, dt)

    def _slowing(self, budget: float, toward: np.ndarray) -> float:
        """The speed factor for the arm where it is, the hand heading for `toward`; counts
        the time stopped or slowed."""
        heading = toward - self.position
        n = float(np.linalg.norm(heading))
        f = speed_factor(self._arm, self.position, self.reaction,
                         heading / n if n > 1e-9 else None)
        if f == 0.0:
            self.waited_s += budget
        elif f < 1.0:
            self.slowed_s += budget
        return f

    def _react_in_reach(self, target: np.ndarray, budget: float, remaining: list[str]):
        """Speed factor of this reach step (0: wait), or None after re-choosing the can.

        The hand waits when the arm is in its way (within stop_distance_m), and when the arm
        is at its can while the hand is near it (within slow_distance_m). Waiting patience_s
        makes the person reconsider: with rechoose_prob they go for another can that the arm
        is not at; if they keep their can and the arm stands still, they go ahead and reach
        for it past the standing arm (a person does not wait for an arm that waits for them).
        """
        r, arm = self.reaction, self._arm
        still = float(np.linalg.norm(arm.tcp_velocity)) < STILL_SPEED
        if not still:
            self._go_ahead = False
        if self._go_ahead:
            return 1.0
        blocked = target_blocked(arm, target, r) and \
            float(np.linalg.norm(target - self.position)) < r.slow_distance_m
        f = 0.0 if blocked else self._slowing(budget, target)
        if blocked:
            self.waited_s += budget
        if f > 0.0:
            self._waiting = 0.0
            return f
        self._waiting += budget
        if self._waiting + 1e-9 < r.patience_s:
            return 0.0
        self._waiting = 0.0
        keep = self._react_rng.random() >= r.rechoose_prob
        others = [c for c in remaining
                  if c != self.goal_id and not target_blocked(arm, self.goals[c], r)]
        if keep or not others:
            self._go_ahead = still
            return 1.0 if still else 0.0
        self.rechosen += 1
        self._start_reach(others, exclude=None)
        return None

    def _start_reach(self, candidates: Sequence[str], exclude: str | None,
                     allow_switch: bool = True) -> None:
        pool = sorted(c for c in candidates if c != exclude) or sorted(candidates)
        if self._arm is not None:     # leave the arm the can it is about to take
            mine = [c for c in pool if c not in claimed(self._arm, self.goals, pool, self.reaction)]
            if mine and len(mine) < len(pool):
                self.avoided += 1
                pool = mine
        self.goal_id = pool[int(self._rng.integers(len(pool)))]
        self.phase = REACH
        self._go_ahead = False
        self._reach_origin = self.position.copy()
        self._switch_at = None
        if allow_switch and self.params.erratic_switch_prob > 0:
            if self._rng.random() < self.params.erratic_switch_prob:
                self._switch_at = float(self._rng.uniform(0.3, 0.7))
        if self.params.motion == "minjerk":
            self._plan_segments(self.goals[self.goal_id])

    def _plan_segments(self, goal: np.ndarray) -> None:
        """Minimum-jerk pieces from here to goal: one curved reach, or (hesitating) a part,
        a step back and the rest."""
        p, rng = self.params, self._shape_rng
        start = self.position.copy()
        self._segments, self._seg_time = [], 0.0
        self._offset = np.zeros(3)
        pieces = [(start, goal)]
        if p.hesitate_prob > 0 and rng.random() < p.hesitate_prob:
            u = goal - start
            length = float(np.linalg.norm(u))
            if length > 0.3:
                mid = start + float(rng.uniform(0.35, 0.6)) * u
                back = mid - 0.15 * u / length
                pieces = [(start, mid), (mid, back), (back, goal)]
        bow = np.array([0.0, 0.0])
        for a, b in pieces:
            u = b - a
            length = float(np.linalg.norm(u))
            side = np.cross(u, [0.0, 0.0, 1.0])
            if np.linalg.norm(side) < 1e-9:
                side = np.array([1.0, 0.0, 0.0])
            side /= np.linalg.norm(side)
            bow = float(rng.uniform(-1.0, 1.0)) * p.curvature * length
            ctrl = 0.5 * (a + b) + bow * side
            # the duration that gives the set mean speed over the curve's length
            ts = np.linspace(0.0, 1.0, 21)[:, None]
            pts = (1 - ts) ** 2 * a + 2 * ts * (1 - ts) * ctrl + ts ** 2 * b
            arc = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
            self._segments.append((a, ctrl, b, max(arc / p.speed, 1e-6)))

    def _follow_segments(self, budget: float) -> float:
        """Advance along the minimum-jerk pieces; returns the unused time once arrived."""
        p = self.params
        while self._segments and budget > 1e-12:
            a, ctrl, b, T = self._segments[0]
            used = min(budget, T - self._seg_time)
            self._seg_time += used
            budget -= used
            x = min(self._seg_time / T, 1.0)
            s = x ** 3 * (10 - 15 * x + 6 * x * x)      # minimum jerk, rest to rest
            base = (1 - s) ** 2 * a + 2 * s * (1 - s) * ctrl + s ** 2 * b
            if p.noise > 0 and used > 0:
                self._offset = self._offset + self._noise_rng.normal(0.0, p.noise * np.sqrt(used), 3)
            last = len(self._segments) == 1
            # the noise fades out on the last piece so the hand arrives at the goal
            self.position = base + (self._offset * (1 - s) if last else self._offset)
            if self._seg_time >= T - 1e-12:
                self._segments.pop(0)
                self._seg_time = 0.0
        return budget
    def _grasped(self) -> None:
        self.phase = GRASP
        self.carrying = self.goal_id
        self._timer = self.params.linger
        self._switch_at = None

    def _to_idle(self, pause: float) -> None:
        self.phase = IDLE
        self.goal_id = ""
        self._timer = pause

    def _within_grasp(self) -> bool:
        g = self.goals.get(self.goal_id)
        return g is not None and float(np.linalg.norm(g - self.position)) <= self.params.grasp_distance

    def _progress(self) -> float:
        total = np.linalg.norm(self.goals[self.goal_id] - self._reach_origin)
        if total < 1e-9:
            return 1.0
        return 1.0 - float(np.linalg.norm(self.goals[self.goal_id] - self.position)) / total

    def _move_toward(self, target: np.ndarray, budget: float, tolerance: float) -> float:
        """Straight-line motion at `speed` plus a Wiener increment; returns the unused time."""
        p = self.params
        delta = target - self.position
        dist = float(np.linalg.norm(delta))
        # Aim for a point slightly inside the tolerance so noise cannot keep it hovering.
        travel = max(dist - 0.5 * tolerance, 0.0)
        t_needed = travel / p.speed
        if t_needed <= 0.0:
            return budget
        used = min(budget, t_needed)
        direction = delta / dist
        if self._arm is not None:
            direction = detour(self._arm, self.position, direction, self.reaction)
        self.position = self.position + direction * p.speed * used
        if p.noise > 0:
            self.position = self.position + self._noise_rng.normal(0.0, p.noise * np.sqrt(used), 3)
        return budget - used


def _point(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be 3 finite numbers, got {v!r}")
    return a


@dataclass
class HumanCrowd:
    """Several hands of one episode, with seeds derived from the episode seed."""
    models: list[HumanModel] = field(default_factory=list)

    def step(self, dt: float, remaining_ids: Iterable[str],
             arm: ArmView | None = None) -> dict[str, np.ndarray]:
        remaining = list(remaining_ids)
        return {m.human_id: m.step(dt, remaining, arm) for m in self.models}

    def __iter__(self):
        return iter(self.models)

    def __len__(self) -> int:
        return len(self.models)


def humans_for_scenario(scenario, params: HumanParams | None = None, seed: int = 0,
                        human_ids: Sequence[str] | None = None,
                        reaction: ReactionParams | None = None) -> HumanCrowd:
    """One HumanModel per scenario human (hrc_prm Scenario), goals = the cans' grasp points.

    grasp_distance defaults to the scenario's D_g so the hand and the world agree on arrival.
    """
    from hrc_prm.scenario import can_grasp_point  # the one definition of a can's grasp point

    base = params or HumanParams()
    if params is None or params.grasp_distance == HumanParams.grasp_distance:
        base = replace(base, grasp_distance=float(scenario.distances.d_g))
    goals = {c.id: np.asarray(can_grasp_point(c), dtype=float) for c in scenario.cans}
    wanted = list(human_ids) if human_ids else [h.id for h in scenario.humans]
    known = {h.id: (i, h) for i, h in enumerate(scenario.humans)}
    models = []
    for hid in wanted:
        if hid not in known:
            raise ValueError(f"human id {hid!r} is not in scenario {scenario.name!r} "
                             f"(has {sorted(known)})")
        i, h = known[hid]
        models.append(HumanModel(h.id, h.start, h.dropoff, goals, base, derive_seed(seed, i),
                                 reaction))
    return HumanCrowd(models)
