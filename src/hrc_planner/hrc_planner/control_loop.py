"""The planner's control loop, without ROS: inputs in, trajectories (or brakes) out.

The planner node and the headless runner drive this same object, so the loop that is
measured is the loop that ships. It holds the latest valid inputs and the hand-velocity
filter, the staleness rules and watchdogs, the brake and deferred-brake logic, the planner
input of each control step and the timing of the trajectory that comes back.

A control step has two halves, so that the search can run elsewhere (a worker process in
the node, inline in the runner): `step(now)` returns a brake `Command` or a `PlanRequest`;
`complete(request, decision, now)` turns the planner's `Decision` into the `Command` to
send. Every method takes `now`, the caller's clock (the node's ROS clock, or the runner's
simulated time), in seconds on the same time base as the message stamps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from hrc_planner import inputs
from hrc_planner.pomdp.planners import Decision, PlannerInput, align_to_now

MAX_ALIGN_S = 0.5            # a trajectory is shifted by at most this (its planning + input age)
HAND_VELOCITY_GAIN = 0.3     # low-pass weight of the newest hand velocity sample
HAND_VELOCITY_MAX_GAP_S = 0.5  # hand points further apart than this do not make a velocity


@dataclass
class Command:
    """What to send after a loop call: a trajectory (None: nothing to send; no way points:
    the world's stop) and the status."""
    action: str                        # "move_to_goal" | "retreat" | "brake"
    target: int = -1                   # can index, -1 for none
    waypoints: np.ndarray | None = None  # (M, 6) joint positions
    times: np.ndarray | None = None    # (M,) seconds from now
    velocities: np.ndarray | None = None  # (M, 6) joint velocities at the way points
    planning_time_s: float = 0.0
    stats: dict = field(default_factory=dict)
    reason: str = ""


@dataclass
class PlanRequest:
    """One control step's planner input, and when it was taken."""
    seq: int
    input: PlannerInput
    planned_at: float     # stamp of the joint state it was planned from
    issued_at: float      # the loop's clock when the request was made


class ControlLoop:
    """The planner's inputs, watchdogs and brakes around one planner (`PlannerStack`).

    `log(message)` receives throttled warnings; `event(what, detail)` is called when a
    watchdog fires (the node publishes a WATCHDOG safety event).
    """

    def __init__(self, stack, log: Callable[[str], object] = lambda _m: None,
                 event: Callable[[str, str], object] = lambda _w, _d: None):
        cfg = self.cfg = stack.config
        self.stack = stack
        self.planner = stack.planner
        self.robot = stack.robot
        self.scenario = stack.scenario
        self.log = log
        self.event = event
        self.goal_ids = list(stack.roadmap.goal_ids)
        self.goal_index = {g: i for i, g in enumerate(self.goal_ids)}
        self.human_ids = [h.id for h in self.scenario.humans]
        self.box = inputs.workspace_box(self.scenario.table.center, self.scenario.table.size,
                                        cfg.workspace_margin_m, cfg.workspace_height_m)
        self.can_positions = {c.id: np.asarray(c.position, float) for c in self.scenario.cans}
        from hrc_prm.robot import JOINT_NAMES
        self.joint_names = list(JOINT_NAMES)
        self.q = self.qdot = None
        self.joint_stamp: float | None = None
        self.hands = {h: None for h in self.human_ids}
        self.hand_vel = {h: np.zeros(3) for h in self.human_ids}
        self.hand_stamp: dict = {h: None for h in self.human_ids}
        self.beliefs = {h: None for h in self.human_ids}
        self.true_goal = {h: "" for h in self.human_ids}
        self.remaining = set(self.goal_ids)
        self.have_scene = False
        self.dogs = {"joint_state": inputs.Watchdog("joint_state", cfg.joint_timeout_s)}
        for h in self.human_ids:
            self.dogs[f"hand.{h}"] = inputs.Watchdog(f"hand.{h}", cfg.hand_timeout_s)
            self.dogs[f"belief.{h}"] = inputs.Watchdog(f"belief.{h}", cfg.belief_timeout_s)
        self.counters = {"decisions": 0, "brakes": 0, "stale_brakes": 0, "watchdog_brakes": 0,
                         "voided_decisions": 0, "overruns": 0}
        self.rejections = inputs.Rejections(log, period=cfg.log_throttle_s)
        self.decision_times: list[float] = []   # planning time of each decision, s
        self.latencies: list[float] = []        # request to completion on the loop's clock, s
        self.trials: list[int] = []             # DESPOT trials of each decision
        self.armed = False          # watchdog firings count from here (see stale_reason)
        self.episode_started: bool | None = None   # the world's word, when there is a world
        self.braking = False        # a stale-input brake was sent and nothing moved since
        self.last_brake_at = -math.inf
        self.in_flight: PlanRequest | None = None
        self._seq = 0
        self._last_warn: dict = {}

    # -- inputs -----------------------------------------------------------------------------
    def on_joint_state(self, names: Sequence[str], position, velocity, stamp: float,
                       now: float) -> None:
        """A /joint_states message."""
        cfg = self.cfg
        res = inputs.check_joint_state(names, position, velocity, stamp, now, self.joint_names,
                                       self.robot.joint_lower, self.robot.joint_upper,
                                       self.joint_stamp, cfg.max_stamp_age_s, cfg.max_stamp_future_s)
        if res.reason is not None:
            self.rejections.reject("joint_state", res.reason, res.detail)
            return None
        self.q, self.qdot, self.joint_stamp = res.q, res.qdot, float(stamp)
        self.dogs["joint_state"].feed(now)
        return None

    def on_hand(self, h: str, point, frame_id: str, stamp: float, now: float) -> None:
        """A /<h>/hand point; also low-passes the hand's velocity (its phase is read off it)."""
        cfg = self.cfg
        pt = np.asarray(point, dtype=float)
        reason, detail = inputs.check_hand(pt, frame_id, stamp, now, self.box, self.hand_stamp[h],
                                           cfg.max_stamp_age_s, cfg.max_stamp_future_s)
        if reason is not None:
            self.rejections.reject("hand", reason, f"{h}: {detail}")
            return
        last, t_last = self.hands[h], self.hand_stamp[h]
        if last is not None and t_last is not None and stamp - t_last < HAND_VELOCITY_MAX_GAP_S:
            g = HAND_VELOCITY_GAIN
            self.hand_vel[h] = (1 - g) * self.hand_vel[h] + g * (pt - last) / (stamp - t_last)
        self.hands[h] = pt
        self.hand_stamp[h] = float(stamp)
        self.dogs[f"hand.{h}"].feed(now)

    def on_belief(self, h: str, goal_ids, probabilities, human_id: str, stamp: float,
                  now: float) -> None:
        cfg = self.cfg
        reason, detail, b = inputs.check_belief(goal_ids, probabilities, self.goal_index, human_id,
                                                h, stamp, now, cfg.max_stamp_age_s,
                                                cfg.max_stamp_future_s)
        if reason is not None:
            self.rejections.reject("goal_belief", reason, f"{h}: {detail}")
            return
        self.beliefs[h] = b
        self.dogs[f"belief.{h}"].feed(now)

    def on_scene(self, objects: Sequence[inputs.SceneObjectIn], scenario: str,
                 frame_id: str) -> None:
        reason, detail, ids = inputs.check_scene(objects, self.can_positions, scenario,
                                                 self.scenario.name, frame_id)
        if reason is not None:
            self.rejections.reject("scene", reason, detail)
            return
        self.remaining = ids
        self.have_scene = True

    def on_task_status(self, started: bool) -> None:
        """The world's /task_status: whether the episode's clock runs (scripts/run_stack.sh
        holds it until the graph is ready)."""
        self.episode_started = bool(started)

    def on_true_goal(self, h: str, goal_id: str) -> None:
        """Ground truth for the oracle baseline (no other planner uses it)."""
        if h in self.true_goal:
            self.true_goal[h] = str(goal_id)

    def reject_internal(self, source: str, err: Exception) -> None:
        """A callback failed on odd input: counted and logged, never a crash."""
        self.rejections.reject(source, "internal_error", f"{type(err).__name__}: {err}")

    # -- watchdogs ----------------------------------------------------------------------------
    def stale_reason(self, now: float) -> str:
        """Why the arm must not move now ('' when every input is fresh); also counts each
        watchdog's firing (fresh -> stale) with a throttled log line and an event.

        Firings count once the watchdogs are armed: the first time every input is fresh at
        once during the episode (when a world says whether it runs, once it does). Inputs
        slow to start, and the stalls of a graph still starting up, are not faults."""
        for name, dog in self.dogs.items():
            edge = dog.update(now)
            if not self.armed:
                continue
            if edge == "fired":
                detail = f"no valid {name} for {dog.age(now):.3f} s > {dog.timeout:g} s: braking"
                self.rejections.fire(name, detail)
                self.event(name, detail)
            elif edge == "recovered" and dog.fired:
                self._warn(f"recovered.{name}", f"watchdog {name}: input back after "
                                                f"{dog.fired} firing(s)")
        parts = []
        if self.q is None or self.dogs["joint_state"].stale:
            parts.append("stale joint state")
        if not self.have_scene:
            parts.append("no scene")
        hands = [h for h in self.human_ids if self.dogs[f"hand.{h}"].stale]
        if hands:
            parts.append(f"stale hand {','.join(hands)}")
        beliefs = [h for h in self.human_ids if self.dogs[f"belief.{h}"].stale]
        if beliefs:
            parts.append(f"stale belief {','.join(beliefs)}")
        if not parts and not self.armed and self.episode_started is not False:
            self.armed = True
            for dog in self.dogs.values():
                dog.fired = 0
        return "; ".join(parts)

    def watchdog(self, now: float) -> Command | None:
        """Between control steps (also while a search runs): brake at once on stale input."""
        reason = self.stale_reason(now)
        if reason and not self.braking:
            self.counters["watchdog_brakes"] += 1
            return self.brake(reason, now)
        return None

    def readiness(self, now: float) -> tuple[bool, str]:
        """Ready for an episode: every input fresh (the caller adds its own conditions, such
        as a warm model)."""
        reason = self.stale_reason(now)
        return (not reason, reason or "inputs fresh")

    def watchdog_firings(self) -> int:
        """Firings since the watchdogs were armed."""
        return sum(d.fired for d in self.dogs.values()) if self.armed else 0

    # -- brakes -------------------------------------------------------------------------------
    def brake(self, reason: str, now: float) -> Command:
        """The world's stop (an empty trajectory: the fastest stop within the limits from the
        arm's own state, along its motion), counted and logged once per stale spell and sent
        again at every control step of it, so that a controller that missed the first one
        (a late subscriber, a lost sample) stops too. It needs no joint state, so it is sent
        even before the first one and from a stalled process."""
        cmd = Command("brake", reason=reason)
        cmd.waypoints, cmd.times = np.zeros((0, len(self.joint_names))), np.zeros(0)
        cmd.velocities = np.zeros((0, len(self.joint_names)))
        if self.braking:
            return cmd
        self.counters["stale_brakes"] += 1
        self._warn("stale_brakes", f"braking: {reason}")
        self.braking = True
        self.last_brake_at = now
        return cmd

    # -- the control step ---------------------------------------------------------------------
    def step(self, now: float) -> Command | PlanRequest | None:
        """One control step: a brake on stale input, None while the last search still runs
        (counted as an overrun), otherwise the request to plan from."""
        reason = self.stale_reason(now)
        if reason:
            return self.brake(reason, now)
        if self.in_flight is not None:
            self.counters["overruns"] += 1
            return None
        remaining = self._remaining_mask()
        probs = [self.beliefs[h] if self.beliefs[h] is not None else remaining.astype(float)
                 for h in self.human_ids]
        true_goals = [self.goal_index.get(self.true_goal[h], -1) for h in self.human_ids]
        inp = PlannerInput(self.q.copy(), [self.hands[h].copy() for h in self.human_ids],
                           remaining, probs, true_goals, qdot=None if self.qdot is None else self.qdot.copy(),
                           hand_velocities=[self.hand_vel[h].copy() for h in self.human_ids])
        self._seq += 1
        planned_at = self.joint_stamp if self.joint_stamp is not None else now
        self.in_flight = PlanRequest(self._seq, inp, planned_at, now)
        return self.in_flight

    def complete(self, request: PlanRequest, decision: Decision, now: float) -> Command | None:
        """The command of a finished search: its trajectory from the joint state it was
        planned from, as from now; a brake if an input went stale meanwhile; None (and
        counted) if a brake was sent after the request, since the plan started from a motion
        the arm no longer has."""
        if self.in_flight is not None and self.in_flight.seq == request.seq:
            self.in_flight = None
        self.counters["decisions"] += 1
        self.decision_times.append(float(decision.planning_time_s))
        self.latencies.append(float(now - request.issued_at))
        self.trials.append(int(decision.stats.get("trials", 0)))
        if decision.kind == "brake":
            self.counters["brakes"] += 1
        reason = self.stale_reason(now)
        if reason:
            return self.brake(reason, now)
        if self.last_brake_at >= request.issued_at:
            self.counters["voided_decisions"] += 1
            return None
        late = min(max(now - request.planned_at, 0.0), MAX_ALIGN_S)
        waypoints, times = align_to_now(decision.waypoints, decision.times, late)
        self.braking = False
        return Command(decision.kind, decision.target, waypoints, times,
                       velocities=np.zeros_like(waypoints),
                       planning_time_s=decision.planning_time_s, stats=dict(decision.stats),
                       reason=decision.stats.get("reason", ""))

    def abandon(self, request: PlanRequest, reason: str, now: float) -> Command:
        """A search that cannot finish (its worker died): count it and brake."""
        if self.in_flight is not None and self.in_flight.seq == request.seq:
            self.in_flight = None
        self.rejections.reject("internal", "decision_failed", reason)
        self.braking = False
        return self.brake(f"decision failed: {reason}", now)

    # -- reporting ----------------------------------------------------------------------------
    def summary(self) -> dict:
        """Counters and decision-time percentiles (the node writes them on exit)."""
        def pct(xs, q):
            return float(np.percentile(xs, q)) if xs else None
        out = dict(self.counters)
        out.update(self.rejections.values())
        out["watchdog_firings"] = self.watchdog_firings()
        out["decision_time_p50_s"] = pct(self.decision_times, 50)
        out["decision_time_p99_s"] = pct(self.decision_times, 99)
        out["decision_latency_p50_s"] = pct(self.latencies, 50)
        out["decision_latency_p99_s"] = pct(self.latencies, 99)
        out["trials_mean"] = float(np.mean(self.trials)) if self.trials else None
        out["decision_times_s"] = [round(x, 5) for x in self.decision_times]
        out["trials"] = list(self.trials)
        return out

    def diagnostics(self, now: float) -> tuple[str, str, dict]:
        """(level 'ok' | 'warn', message, key-value counters) for /diagnostics."""
        rej = self.rejections
        stale = [n for n, d in self.dogs.items() if d.is_stale(now)]
        values = dict(self.counters)
        values.update(rej.values())
        values["have_scene"] = self.have_scene
        for n, d in self.dogs.items():
            values[f"age.{n}"] = f"{d.age(now):.3f}" if math.isfinite(d.age(now)) else "never"
            values[f"max_gap.{n}"] = f"{d.max_gap:.3f}"
        level = "warn" if rej.rejected_total or stale else "ok"
        message = (f"stale: {', '.join(stale)}" if stale else
                   f"{rej.rejected_total} inputs rejected" if rej.rejected_total else "ok")
        return level, message, values

    def _remaining_mask(self) -> np.ndarray:
        return np.array([g in self.remaining for g in self.goal_ids])

    def _warn(self, key: str, msg: str) -> None:
        import time
        t = time.monotonic()
        if t - self._last_warn.get(key, -math.inf) >= self.cfg.log_throttle_s:
            self._last_warn[key] = t
            self.log(f"{msg} (counted: {self.counters[key]})" if key in self.counters else msg)
