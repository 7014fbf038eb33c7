"""One headless episode: the live graph's cores, stepped in one process in simulated time.

No DDS and no real-time waits, so hundreds of seeded episodes run in batch, and the loop is
the live one: the world, the person and the belief tracker are built from their nodes'
configuration files (hrc_sim.config, hrc_belief.params), and the planner is the planner
node's `ControlLoop` around the planner of config/planner.yaml (hrc_planner.config). As in
the graph, the person moves and publishes a hand point every human step (50 Hz), the belief
tracker answers each point, the world steps every 10 ms and reports its joint state, and
every control period the loop decides and commands a trajectory, timed from the joint state
it was planned from. The clock is the world's: every stamp and every `now` is simulated
time, so the loop's watchdogs and input checks run as live and never fire in nominal runs.

An episode changes those files' parameters by their own names and ships the rest. One
difference from the node, on purpose: DESPOT's wall-time cap (time_budget_s) is off unless
the episode sets it, so a batch run's results do not depend on the machine's load; the trial
budget is the node's.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

# The live node's search takes this long from request to command (bench_live: median
# request-to-command latency of the shipped 12-trial DESPOT on the 2-core development
# machine, 38-49 ms); the runner delays a search's command by it, as the graph does.
SEARCH_DELAY_S = 0.04
SEARCHING = ("despot", "oracle", "clairvoyant")
ALGORITHMS_HEADLESS = ("despot", "predict_then_act", "greedy", "oracle", "clairvoyant", "none")

def _pairs(changes) -> tuple:
    """(name, value) pairs, sorted by name, from a mapping or pairs: hashable and ordered."""
    return tuple(sorted(dict(changes).items()))


@dataclass(frozen=True)
class EpisodeConfig:
    """One episode: the nodes' shipped configuration files with this episode's changes.

    `planner`, `human` and `world` change parameters of config/planner.yaml, config/human.yaml
    and config/world.yaml by the nodes' own names, e.g. `planner={"trials_per_step": 4}`,
    `human={"speed": 2.0}`, `world={"safety_enabled": False}` (mappings or (name, value)
    pairs). DESPOT's wall-time cap is off unless `planner` sets time_budget_s (see above)."""
    scenario: str = "default"
    algorithm: str = "despot"
    seed: int = 0
    max_time_s: float = 120.0
    # s from a control step's request to its command taking effect, while the world goes on;
    # None: as the planner node (SEARCH_DELAY_S for DESPOT and the oracle, none for the
    # baselines, whose decisions take 1-7 ms live)
    decision_delay_s: float | None = None
    cache_dir: str | None = None                # the roadmap cache (None: the default one)
    planner: tuple = ()
    human: tuple = ()
    world: tuple = ()

    def __post_init__(self):
        for name in ("planner", "human", "world"):
            object.__setattr__(self, name, _pairs(getattr(self, name)))

    def changed(self, *, planner=(), human=(), world=(), **fields) -> "EpisodeConfig":
        """A copy with more parameter changes (merged over these) and other fields replaced."""
        return replace(self, planner={**dict(self.planner), **dict(planner)},
                       human={**dict(self.human), **dict(human)},
                       world={**dict(self.world), **dict(world)}, **fields)

    def as_dict(self) -> dict:
        d = asdict(self)
        d.update(planner=dict(self.planner), human=dict(self.human), world=dict(self.world))
        return d

    def delay_s(self) -> float:
        if self.decision_delay_s is not None:
            return float(self.decision_delay_s)
        return SEARCH_DELAY_S if self.algorithm in SEARCHING else 0.0

    def planner_config(self):
        """The planner's PlannerConfig: planner.yaml with this episode's changes."""
        from hrc_planner.config import PlannerConfig
        changes = {"time_budget_s": 0.0, **dict(self.planner)}
        changes.update(scenario=self.scenario, seed=self.seed,
                       algorithm="greedy" if self.algorithm == "none" else self.algorithm,
                       cache_dir=self.cache_dir or "")
        return PlannerConfig.shipped(**changes)

    def human_values(self) -> dict:
        from hrc_sim.config import node_values
        return node_values("human", dict(self.human))

    def world_values(self) -> dict:
        from hrc_sim.config import node_values
        return node_values("world", dict(self.world))


@dataclass
class EpisodeResult:
    config: dict
    done: bool
    completion_time_s: float | None
    cans_by_agent: dict
    contacts: int                    # arm-hand contacts
    contacts_scene: int              # arm-table / arm-can (not its target) contacts
    separation_violations: int
    min_separation_m: float | None
    brakes: int
    conflicts: int
    decisions: int
    decision_times_s: list = field(default_factory=list)
    events: list = field(default_factory=list)
    wall_time_s: float = 0.0
    # hand contacts while the arm stood still (the hand ran into it: stopping cannot help)
    contacts_arm_standing: int = 0
    protective_stops: int = 0
    speed_reductions: int = 0
    watchdog: int = 0                # the world's dead-man
    retreats: int = 0
    taken: list = field(default_factory=list)   # [{"id", "by", "t"}] in the order taken
    planner_watchdogs: int = 0       # the control loop's input watchdogs that fired
    trials_mean: float = 0.0         # DESPOT trials per decision
    # the fastest joint's speed as a fraction of its limit, over the world's steps in which
    # the arm moves: median and 90th percentile (how close the motion comes to the limits)
    arm_speed_fraction_p50: float = 0.0
    arm_speed_fraction_p90: float = 0.0
    # what the robot cost the people: task time minus the same cans alone (any person), and
    # (hrc_sim.reaction; 0 for an oblivious person) how it came about
    human_lost_s: float = 0.0
    human_waited_s: float = 0.0      # stopped for the arm, summed over the people
    human_slowed_s: float = 0.0      # moving slower than their own speed for the arm
    human_rechosen: int = 0          # reaches given up for another can because of the arm
    human_avoided: int = 0           # choices that left the arm the can it was about to take

    def as_dict(self) -> dict:
        return asdict(self)


class Setup:
    """What the episodes of one scenario and roadmap share (loaded once per process)."""

    def __init__(self, cfg: EpisodeConfig):
        from hrc_planner.pomdp.hrc_model import RoadmapArrays
        from hrc_prm.roadmap import load_or_build
        from hrc_prm.robot import RobotModel
        from hrc_prm.scenario import load_scenario

        pc = cfg.planner_config()
        self.scenario = load_scenario(cfg.scenario)
        self.robot = RobotModel.for_scenario(self.scenario)
        self.roadmap = load_or_build(self.scenario, self.robot, n_prm=pc.n_prm, k=pc.k,
                                     seed=pc.roadmap_seed, cache_dir=pc.cache_dir or None,
                                     log=lambda *a, **k: None)
        self.arrays = RoadmapArrays.from_roadmap(self.roadmap, self.robot, self.scenario)


_SETUPS: dict = {}


def get_setup(cfg: EpisodeConfig) -> Setup:
    pc = cfg.planner_config()
    key = (cfg.scenario, pc.n_prm, pc.k, pc.roadmap_seed, cfg.cache_dir)
    if key not in _SETUPS:
        _SETUPS[key] = Setup(cfg)
    return _SETUPS[key]


def build_episode_stack(cfg: EpisodeConfig):
    """The planner of an episode, on the process's shared scenario and roadmap."""
    from hrc_planner.config import build_stack
    setup = get_setup(cfg)
    return build_stack(cfg.planner_config(), scenario=setup.scenario, robot=setup.robot,
                       roadmap=setup.roadmap, arrays=setup.arrays, warm_up=False)


def people_future(humans, remaining, goal_index, human_dt: float, every: int, steps: int):
    """(H, steps + 1, 7) what the clairvoyant planner is told (HrcModel.set_replay): each
    person now and at each of the next `steps` control steps (`every` human steps apart),
    from HumanModel.preview: as they will move if the arm keeps out of their way."""
    rows = []
    for m in humans:
        now = [(m.position, m.goal_id or m.carrying, m.phase, m.pause_left, "")]
        pts = now + [(p.position, p.goal_id, p.phase, p.timer, p.taken)
                     for p in m.preview(human_dt, steps * every, remaining, every)]
        rows.append([[*pos, goal_index.get(g, -1), phase, timer, goal_index.get(taken, -1)]
                     for pos, g, phase, timer, taken in pts])
    return np.asarray(rows, dtype=np.float64).reshape(len(rows), steps + 1, 7)


def run_episode(cfg: EpisodeConfig) -> EpisodeResult:
    """Run one seeded episode to completion (or max_time_s); deterministic for a trial budget."""
    from hrc_belief.goal_inference import HumanBeliefs
    from hrc_belief.params import inference_params
    from hrc_planner.control_loop import ControlLoop, PlanRequest
    from hrc_planner.inputs import SceneObjectIn
    from hrc_prm.robot import JOINT_NAMES
    from hrc_prm.scenario import can_grasp_point
    from hrc_sim.config import human_params, human_step_s, reaction_params, world_params
    from hrc_sim.human import humans_for_scenario
    from hrc_sim.reaction import ArmWatcher
    from hrc_sim.world import World

    wall0 = time.perf_counter()
    setup = get_setup(cfg)
    sc = setup.scenario
    stack = build_episode_stack(cfg)
    loop = ControlLoop(stack)
    goal_ids, human_ids = loop.goal_ids, loop.human_ids
    hv = cfg.human_values()
    world = World(sc, setup.robot, world_params(cfg.world_values()))
    reaction = reaction_params(hv)
    humans = humans_for_scenario(sc, human_params(hv, sc), seed=cfg.seed, reaction=reaction)
    watcher = ArmWatcher(setup.robot) if reaction.enabled else None   # the human node's view
    beliefs = HumanBeliefs(human_ids, inference_params())
    points = {c.id: can_grasp_point(c) for c in sc.cans}
    names = list(JOINT_NAMES)

    def publish_scene(t):
        """/scene after a change: the belief tracker's goals and the planner's cans."""
        rem = world.remaining
        beliefs.set_goals(rem, np.array([points[c] for c in rem]).reshape(-1, 3))
        loop.on_scene([SceneObjectIn(c, tuple(sc.can(c).position), sc.can(c).radius,
                                     sc.can(c).height) for c in rem], sc.name, "world")
        for h in human_ids:     # the tracker re-publishes at once, so the planner sees the removal
            if beliefs[h].t_last is not None:
                publish_belief(h, t)

    def publish_belief(h, t):
        est = beliefs[h]
        loop.on_belief(h, est.goal_ids, est.probabilities, h, t, t)

    def send(cmd):
        if cmd is not None and not isinstance(cmd, PlanRequest) and cmd.waypoints is not None:
            vel = cmd.velocities if cmd.velocities is not None else [[]] * len(cmd.times)
            world.command_trajectory(names, list(zip(cmd.waypoints, cmd.times, vel)))

    publish_scene(0.0)
    loop.on_joint_state(names, world.joint_positions, world.joint_velocities, 0.0, 0.0)
    dt = world.dt
    human_every = max(1, int(round(human_step_s(hv) / dt)))
    control_every = max(1, int(round(stack.config.control_period_s / dt)))
    watchdog_every = max(1, int(round(stack.config.watchdog_period_s / dt)))
    human_dt = human_every * dt
    conflicts = standing_contacts = 0
    target = -1
    delay_steps = max(0, int(round(cfg.delay_s() / dt)))
    plan = cfg.algorithm != "none"   # none: no planner, the arm holds its pose (run_stack's none)
    clairvoyant = cfg.algorithm == "clairvoyant"
    pending = None          # (step at which the search returns, request, decision)
    speed_fractions = []
    v_limit = np.asarray(world.velocity_limits, float)
    k = 0
    try:
        while not world.done and world.elapsed < cfg.max_time_s:
            t = world.elapsed
            if k % human_every == 0:          # the human node's tick: move, publish the hand
                arm = watcher.look(world.joint_positions, t) if watcher is not None else None
                for m, (hid, p) in zip(humans, humans.step(human_dt, world.remaining, arm).items()):
                    world.set_hand(hid, p, stamp=t)
                    loop.on_hand(hid, p, "world", t, t)
                    loop.on_true_goal(hid, m.goal_id or m.carrying)   # /<h>/true_goal
                    beliefs.update(hid, t, p)
                    publish_belief(hid, t)
            if plan and k % control_every == 0:   # the planner node's control timer
                out = loop.step(t)
                if isinstance(out, PlanRequest):
                    if clairvoyant:
                        out.input.future = people_future(
                            humans, world.remaining, loop.goal_index, human_dt,
                            max(1, control_every // human_every), stack.config.search_depth)
                    pending = (k + delay_steps, out, stack.planner.decide(out.input))
                else:
                    send(out)
            elif plan and k % watchdog_every == 0:   # the planner node's watchdog timer
                send(loop.watchdog(t))
            if pending is not None and k >= pending[0]:   # the search's answer arrives
                out = loop.complete(pending[1], pending[2], t)
                pending = None
                if out is not None and out.action != "brake":
                    target = out.target
                send(out)
            res = world.step()                # the world node's tick
            k += 1
            if world.moving:
                speed_fractions.append(float(np.max(np.abs(world.joint_velocities) / v_limit)))
            if not world.moving and any(e.kind == 0 and e.agent_b in human_ids for e in res.events):
                standing_contacts += 1
            if res.taken:
                for cid, who in res.taken:
                    if who != "robot" and target >= 0 and goal_ids[target] == cid:
                        conflicts += 1
                publish_scene(world.elapsed)
            send(loop.on_joint_state(names, world.joint_positions, world.joint_velocities,
                                     world.elapsed, world.elapsed))
        summary = world.summary()
        contact_events = [e for e in world.events if e.kind == 0]
        hand_contacts = sum(1 for e in contact_events if e.agent_b in human_ids or e.agent_a in human_ids)
        scene_contacts = len(contact_events) - hand_contacts
        events = [e.as_dict() for e in world.events if e.kind in (0, 1)]
        se = summary["safety_events"]
    finally:
        world.close()
    ms = summary["min_separation_m"]
    return EpisodeResult(
        config=cfg.as_dict(), done=bool(summary["done"]),
        completion_time_s=summary["completion_time_s"],
        cans_by_agent=summary["cans_by_agent"], taken=summary["taken"],
        contacts=hand_contacts, contacts_scene=scene_contacts, events=events,
        separation_violations=int(se["separation_violations"]),
        min_separation_m=None if ms is None or not math.isfinite(ms) else float(ms),
        brakes=loop.counters["brakes"], conflicts=conflicts, decisions=loop.counters["decisions"],
        decision_times_s=list(loop.decision_times), wall_time_s=time.perf_counter() - wall0,
        contacts_arm_standing=standing_contacts, protective_stops=int(se["protective_stops"]),
        speed_reductions=int(se["speed_reductions"]), watchdog=int(se["watchdog"]),
        retreats=int(se["retreats"]), planner_watchdogs=loop.watchdog_firings(),
        trials_mean=float(np.mean(loop.trials)) if loop.trials else 0.0,
        arm_speed_fraction_p50=float(np.percentile(speed_fractions, 50)) if speed_fractions else 0.0,
        arm_speed_fraction_p90=float(np.percentile(speed_fractions, 90)) if speed_fractions else 0.0,
        human_lost_s=float(sum(m.time_lost(human_dt) for m in humans)),
        human_waited_s=float(sum(m.waited_s for m in humans)),
        human_slowed_s=float(sum(m.slowed_s for m in humans)),
        human_rechosen=int(sum(m.rechosen for m in humans)),
        human_avoided=int(sum(m.avoided for m in humans)))
