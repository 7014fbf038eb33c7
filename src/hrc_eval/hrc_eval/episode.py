"""One headless episode: the world, human, belief and planner cores stepped in one process.

The same cores the ROS nodes wrap, with no DDS and no real-time waits, so hundreds of seeded
episodes run in batch. The loop mirrors the live graph: the human moves its hand every world
step, the belief takes a hand point at the hand topic's rate, and every control step the
planner decides from what the robot can observe and commands a short joint trajectory.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from hrc_planner.pomdp.decision_rules import DecisionRules


@dataclass(frozen=True)
class EpisodeConfig:
    scenario: str = "default"
    algorithm: str = "despot"
    seed: int = 0
    max_time_s: float = 120.0
    control_dt: float = 0.1          # s, planner period
    hand_rate_hz: float = 20.0       # belief updates per second
    # DESPOT: a trial budget makes results independent of the machine's load; None uses time.
    # 12 is the planner node's (hrc_planner/config/planner.yaml; tested to match).
    trials_per_step: int | None = 12
    time_per_step_s: float | None = None
    num_scenarios: int = 48
    search_depth: int = 40
    pruning: float = 0.0
    # DESPOT's decision rules (hrc_planner.pomdp.decision_rules: defaults, meaning)
    default_fallback: bool = DecisionRules.default_fallback
    r_hum: float = -500.0            # R_hum of the planner's model
    d_hum_margin: float = 0.0        # m added to the scenario's D_hum in the planner's model
    shield_relative: bool = DecisionRules.shield_relative
    shield_band_escape: bool = DecisionRules.shield_band_escape
    commit_heading: bool = DecisionRules.commit_heading
    shield_stopping: bool = DecisionRules.shield_stopping
    stopping_margin: float = DecisionRules.stopping_margin
    # Roadmap (cached; see hrc_prm.roadmap.load_or_build)
    n_prm: int = 1000
    k: int = 10
    roadmap_seed: int = 0
    cache_dir: str | None = None
    # Human behaviour (hrc_sim.human.HumanParams fields)
    human_speed: float = 0.5
    human_noise: float = 0.01
    erratic_switch_prob: float = 0.0
    human_motion: str = "straight"   # or "minjerk": curved reaches, bell-shaped speed
    human_curvature: float = 0.25    # minjerk: lateral bow, fraction of the reach length
    hesitate_prob: float = 0.0       # minjerk: per reach, stop and double back part-way
    # The planner's model of the hand speed (None: the true human_speed)
    planner_human_speed: float | None = None
    # Safety functions of the world (hrc_sim.safety, docs/SAFETY.md)
    safety: bool = True              # speed and separation monitoring in the world
    safety_human_speed: float = 2.0  # K, m/s
    safety_reaction_time: float = 0.1  # T_r, s
    retreat: bool = True             # evasive retreat from a closing hand (with safety only)
    command_timeout_s: float = 0.2   # dead-man (0 = off)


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
    watchdog: int = 0
    retreats: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


class Setup:
    """What an episode needs that does not change between episodes of one scenario."""

    def __init__(self, cfg: EpisodeConfig):
        from hrc_prm.roadmap import load_or_build
        from hrc_prm.robot import RobotModel
        from hrc_prm.scenario import load_scenario
        from hrc_planner.pomdp.hrc_model import RoadmapArrays

        self.scenario = load_scenario(cfg.scenario)
        self.robot = RobotModel.for_scenario(self.scenario)
        self.roadmap = load_or_build(self.scenario, self.robot, n_prm=cfg.n_prm, k=cfg.k,
                                     seed=cfg.roadmap_seed, cache_dir=cfg.cache_dir,
                                     log=lambda *a, **k: None)
        self.arrays = RoadmapArrays.from_roadmap(self.roadmap, self.robot, self.scenario)


_SETUPS: dict = {}


def get_setup(cfg: EpisodeConfig) -> Setup:
    key = (cfg.scenario, cfg.n_prm, cfg.k, cfg.roadmap_seed, cfg.cache_dir)
    if key not in _SETUPS:
        _SETUPS[key] = Setup(cfg)
    return _SETUPS[key]


def model_params_for(scenario, dt: float):
    from hrc_planner.pomdp.hrc_model import ModelParams
    d = scenario.distances
    return ModelParams(dt=dt, d_g=d.d_g, d_obs=d.d_obs, d_hum=d.d_hum, d_far=d.d_far,
                       hand_radius=scenario.hand_radius)


def model_options(cfg: EpisodeConfig) -> dict:
    """The HrcModel keyword options of the planner's decision rules in `cfg`."""
    return DecisionRules.from_mapping(asdict(cfg)).model_options()


def run_episode(cfg: EpisodeConfig) -> EpisodeResult:
    """Run one seeded episode to completion (or max_time_s); deterministic for a trial budget."""
    from hrc_belief.goal_inference import HumanBeliefs
    from hrc_planner.despot.solver import DespotConfig
    from hrc_planner.pomdp.hrc_model import HrcModel, HumanMotion
    from hrc_planner.pomdp.planners import PlannerInput, make_planner
    from hrc_prm.robot import JOINT_NAMES
    from hrc_prm.scenario import can_grasp_point
    from hrc_sim.episode import step as sim_step
    from hrc_sim.human import HumanParams, humans_for_scenario
    from hrc_sim.retreat import RetreatParams
    from hrc_sim.safety import SafetyParams
    from hrc_sim.world import World, WorldParams

    wall0 = time.perf_counter()
    setup = get_setup(cfg)
    sc, rm = setup.scenario, setup.roadmap
    goal_ids = list(rm.goal_ids)
    goal_index = {g: i for i, g in enumerate(goal_ids)}
    human_ids = [h.id for h in sc.humans]

    mp = model_params_for(sc, cfg.control_dt)
    mp = replace(mp, d_hum=mp.d_hum + cfg.d_hum_margin,
                 rewards=replace(mp.rewards, human=cfg.r_hum),
                 human=HumanMotion(speed=cfg.human_speed if cfg.planner_human_speed is None
                                   else cfg.planner_human_speed, noise=cfg.human_noise))
    model = HrcModel(setup.arrays, [h.start for h in sc.humans], [h.dropoff for h in sc.humans], mp,
                     **model_options(cfg))
    planner = make_planner(
        cfg.algorithm, model, rm,
        config=DespotConfig(num_scenarios=cfg.num_scenarios, search_depth=cfg.search_depth,
                            pruning=cfg.pruning, default_fallback=cfg.default_fallback),
        time_budget=cfg.time_per_step_s, max_trials=cfg.trials_per_step, seed=cfg.seed)

    world = World(sc, setup.robot, WorldParams(
        safety=SafetyParams(enabled=cfg.safety, human_speed=cfg.safety_human_speed,
                            reaction_time=cfg.safety_reaction_time),
        retreat=RetreatParams(enabled=cfg.retreat),
        command_timeout_s=cfg.command_timeout_s))
    humans = humans_for_scenario(sc, HumanParams(
        speed=cfg.human_speed, noise=cfg.human_noise, erratic_switch_prob=cfg.erratic_switch_prob,
        motion=cfg.human_motion, curvature=cfg.human_curvature,
        hesitate_prob=cfg.hesitate_prob), seed=cfg.seed)
    beliefs = HumanBeliefs(human_ids)
    points = {c.id: can_grasp_point(c) for c in sc.cans}

    def sync_goals():
        rem = world.remaining
        beliefs.set_goals(rem, np.array([points[c] for c in rem]).reshape(-1, 3))

    sync_goals()
    substeps = max(1, int(round(cfg.control_dt / world.dt)))
    hand_every = max(1, int(round(1.0 / (cfg.hand_rate_hz * world.dt))))
    brakes = conflicts = 0
    decision_times = []
    target = -1
    step = 0
    hands_prev = [world.hands[h].copy() for h in human_ids]
    standing_contacts = 0
    try:
        while not world.done and world.elapsed < cfg.max_time_s:
            remaining_ids = set(world.remaining)
            remaining = np.array([g in remaining_ids for g in goal_ids])
            probs = []
            for h in human_ids:
                est = beliefs[h]
                p = np.zeros(len(goal_ids))
                for gid, pr in zip(est.goal_ids, est.probabilities):
                    p[goal_index[gid]] = pr
                probs.append(p)
            true_goals = [goal_index.get(m.goal_id, -1) for m in humans]
            hands_now = [world.hands[h].copy() for h in human_ids]
            hand_vel = [(a - b) / cfg.control_dt for a, b in zip(hands_now, hands_prev)]
            hands_prev = hands_now
            inp = PlannerInput(world.joint_positions, hands_now, remaining, probs, true_goals,
                               qdot=world.joint_velocities, hand_velocities=hand_vel)
            t0 = time.perf_counter()
            decision = planner.decide(inp)
            decision_times.append(time.perf_counter() - t0)
            if decision.kind == "brake":
                brakes += 1
            world.command_trajectory(JOINT_NAMES, list(zip(decision.waypoints, decision.times)))
            target = decision.target
            for _ in range(substeps):
                res = sim_step(world, humans)   # humans move, then the world steps
                step += 1
                if not world.moving and any(e.kind == 0 and e.agent_b in human_ids
                                            for e in res.events):
                    standing_contacts += 1
                if res.taken:
                    for cid, who in res.taken:
                        if who != "robot" and target >= 0 and goal_ids[target] == cid:
                            conflicts += 1
                    sync_goals()
                if step % hand_every == 0:
                    for hid in human_ids:
                        beliefs.update(hid, world.elapsed, world.hands[hid])
                if world.done:
                    break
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
        config=asdict(cfg), done=bool(summary["done"]),
        completion_time_s=summary["completion_time_s"],
        cans_by_agent=summary["cans_by_agent"],
        contacts=hand_contacts, contacts_scene=scene_contacts, events=events,
        separation_violations=int(summary["safety_events"]["separation_violations"]),
        min_separation_m=None if ms is None or not math.isfinite(ms) else float(ms),
        brakes=brakes, conflicts=conflicts, decisions=len(decision_times),
        decision_times_s=decision_times, wall_time_s=time.perf_counter() - wall0,
        contacts_arm_standing=standing_contacts, protective_stops=int(se["protective_stops"]),
        speed_reductions=int(se["speed_reductions"]), watchdog=int(se["watchdog"]),
        retreats=int(se["retreats"]))
