"""The planner's one configuration and the one factory that builds a planner from it.

`PARAMS` names every setting once (type, description); `config/planner.yaml` holds the
shipped values. The planner node declares its ROS parameters from this table, and the
headless runner and the benchmarks build their planner through `build_stack` from a
`PlannerConfig` made of the same file, so what is measured is what ships. No rclpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import yaml

from hrc_planner.pomdp.decision_rules import HELP as RULES_HELP
from hrc_planner.pomdp.decision_rules import DecisionRules, rule_type

PACKAGE = "hrc_planner"
NODE = "planner"
ALGORITHMS = ("despot", "predict_then_act", "greedy", "oracle")

# name: (type, description). Node-only settings (no effect in the headless runner) say so.
PARAMS: dict[str, tuple[type, str]] = {
    "scenario": (str, "scenario name or YAML path (must match the world's)"),
    "algorithm": (str, "despot | predict_then_act | greedy | oracle (oracle reads /<human>/true_goal)"),
    "control_period_s": (float, "control step, s"),
    "time_budget_s": (float, "DESPOT wall-time budget per decision, s (0: none; with trials_per_step "
                             "the first reached ends the search)"),
    "trials_per_step": (int, "DESPOT trial budget per decision (0: none, time_budget_s alone)"),
    "num_scenarios": (int, "DESPOT scenarios K"),
    "search_depth": (int, "DESPOT search depth (steps)"),
    "pruning": (float, "DESPOT pruning constant lambda"),
    **{name: (rule_type(name), text) for name, text in RULES_HELP.items()},   # decision rules
    "num_particles": (int, "particles drawn from the goal belief each step"),
    "discount": (float, "discount factor gamma"),
    "r_goal": (float, "R_goal: reward for taking a can"),
    "r_obs": (float, "R_obs: penalty within D_obs of the table or a can"),
    "r_hum": (float, "R_hum: penalty for a moving arm within D_hum of a hand"),
    "r_sb": (float, "R_SB: penalty of the sudden brake"),
    "r_t": (float, "R_t: penalty per step"),
    "d_hum": (float, "D_hum, m (<= 0: the scenario's)"),
    "d_far": (float, "D_far, m, reactive stop distance of the rollout policy (<= 0: the scenario's)"),
    "model_human_speed": (float, "hand speed in the planner's model of the human, m/s"),
    "model_human_noise": (float, "hand noise in the planner's model of the human, m/sqrt(s)"),
    "lookahead_steps": (int, "control steps of motion per commanded trajectory"),
    "hand_timeout_s": (float, "brake when no valid hand point arrived for this long, s (0: off)"),
    "joint_timeout_s": (float, "brake when no valid joint state arrived for this long, s"),
    "belief_timeout_s": (float, "brake when no valid goal belief arrived for this long, s (0: off)"),
    "watchdog_period_s": (float, "node: period of the input-age watchdog between control steps, s"),
    "watchdog_stop": (str, "brake on stale input: fastest (all joints together at 0.75 of their "
                           "acceleration limits, along the current motion) | path (the planner's "
                           "stopping path)"),
    "max_stamp_age_s": (float, "inputs stamped longer ago than this are dropped, s"),
    "max_stamp_future_s": (float, "inputs stamped further ahead than this are dropped, s"),
    "workspace_margin_m": (float, "hand points beyond the table grown by this are dropped, m"),
    "workspace_height_m": (float, "... or higher than this above the table top, m"),
    "log_throttle_s": (float, "s between repeated log lines of one kind"),
    "n_prm": (int, "roadmap size N_PRM"),
    "k": (int, "roadmap neighbours k"),
    "roadmap_seed": (int, "roadmap sampling seed"),
    "cache_dir": (str, "roadmap cache folder ('' : $HRC_CACHE_DIR or ~/.cache/hrc)"),
    "seed": (int, "planner random seed"),
    "command": (bool, "node: publish trajectories (false: plan and report only)"),
    "decision_worker": (str, "node: where the search runs: process (a worker process of its own, "
                             "so the node's I/O cannot take its CPU time) | thread (a thread of the "
                             "node's process)"),
    "executor": (str, "node: rclpy executor: events (EventsExecutor) | single (SingleThreadedExecutor)"),
    "summary_path": (str, "node: write counters and decision-time percentiles here as JSON on exit "
                          "('' : off)"),
}
CHOICES = {"algorithm": ALGORITHMS, "watchdog_stop": ("fastest", "path"),
           "decision_worker": ("process", "thread"), "executor": ("events", "single")}


def config_path() -> Path:
    """config/planner.yaml: the installed share directory first, then the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory
        p = Path(get_package_share_directory(PACKAGE)) / "config" / f"{NODE}.yaml"
        if p.exists():
            return p
    except Exception:  # noqa: BLE001 - not installed: use the source tree
        pass
    return Path(__file__).resolve().parents[1] / "config" / f"{NODE}.yaml"


def defaults() -> dict:
    """The shipped values of every parameter (config/planner.yaml)."""
    data = yaml.safe_load(config_path().read_text()) or {}
    params = (data.get("/**") or {}).get("ros__parameters") or {}
    missing = [n for n in PARAMS if n not in params]
    if missing:
        raise RuntimeError(f"{config_path()} lacks defaults for {missing}")
    unknown = [n for n in params if n not in PARAMS]
    if unknown:
        raise RuntimeError(f"{config_path()} sets unknown parameters {unknown}")
    return {n: coerce(n, params[n]) for n in PARAMS}


def help_text(summary: str, topics: str) -> str:
    """The planner node's --help: usage, what it does, its topics and every parameter."""
    d = defaults()
    lines = [f"usage: ros2 run {PACKAGE} {NODE} [--ros-args -p NAME:=VALUE ... | --params-file FILE]",
             "", summary.strip(), "", topics.strip(), "", f"parameters (defaults from {config_path()}):"]
    lines += [f"  {name} ({typ.__name__}, default {d[name]!r})\n      {desc}"
              for name, (typ, desc) in PARAMS.items()]
    return "\n".join(lines)


def coerce(name: str, value: Any) -> Any:
    """`value` as parameter `name`'s type (an int for a float is fine, 1.5 for an int is not);
    ValueError with the parameter's name otherwise."""
    typ = PARAMS[name][0]
    try:
        if typ is bool:
            if isinstance(value, str):
                if value.lower() in ("true", "1", "yes"):
                    return True
                if value.lower() in ("false", "0", "no"):
                    return False
                raise ValueError(value)
            if isinstance(value, (bool, int)) and value in (0, 1):
                return bool(value)
            raise ValueError(value)
        if typ is int:
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise ValueError(value)
            return int(value)
        if typ is float:
            if isinstance(value, bool):
                raise ValueError(value)
            return float(value)
        return str(value)
    except (TypeError, ValueError) as err:
        raise ValueError(f"parameter {name}: expected {typ.__name__}, got {value!r}") from err


class PlannerConfig:
    """Every planner setting, read-only; attribute access (`cfg.trials_per_step`).

    `PlannerConfig.shipped(**changes)` is config/planner.yaml with `changes` applied: the one
    way the node, the runner and the benchmarks get their settings.
    """

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, Any]):
        unknown = [k for k in values if k not in PARAMS]
        if unknown:
            raise ValueError(f"unknown planner parameters {unknown}")
        missing = [k for k in PARAMS if k not in values]
        if missing:
            raise ValueError(f"planner parameters missing: {missing}")
        vals = {k: coerce(k, values[k]) for k in PARAMS}
        for name, options in CHOICES.items():
            if vals[name] not in options:
                raise ValueError(f"parameter {name}={vals[name]!r}: choose one of {', '.join(options)}")
        for name in ("control_period_s", "joint_timeout_s"):
            if not (vals[name] > 0 and math.isfinite(vals[name])):
                raise ValueError(f"parameter {name} must be > 0, got {vals[name]!r}")
        for name in ("time_budget_s", "trials_per_step", "hand_timeout_s", "belief_timeout_s"):
            if vals[name] < 0:
                raise ValueError(f"parameter {name} must be >= 0, got {vals[name]!r}")
        object.__setattr__(self, "_values", vals)

    @classmethod
    def shipped(cls, **changes) -> "PlannerConfig":
        vals = defaults()
        vals.update(changes)
        return cls(vals)

    def replace(self, **changes) -> "PlannerConfig":
        vals = dict(self._values)
        vals.update(changes)
        return PlannerConfig(vals)

    def as_dict(self) -> dict:
        return dict(self._values)

    @property
    def rules(self) -> DecisionRules:
        return DecisionRules.from_mapping(self._values)

    def __getattr__(self, name):
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(name) from None

    def __setattr__(self, name, value):
        raise AttributeError("PlannerConfig is read-only: use replace()")

    def __eq__(self, other):
        return isinstance(other, PlannerConfig) and self._values == other._values

    def __repr__(self):
        return f"PlannerConfig({self._values!r})"


@dataclass
class PlannerStack:
    """What a planner is made of: the scenario, robot and roadmap it plans on, the POMDP
    model and the decision maker (hrc_planner.pomdp.planners)."""
    config: PlannerConfig
    scenario: Any
    robot: Any
    roadmap: Any
    model: Any
    planner: Any


def model_params(cfg: PlannerConfig, scenario):
    """The HRC model's parameters: the scenario's distances unless the config sets them."""
    from hrc_planner.pomdp.hrc_model import HumanMotion, ModelParams, Rewards
    d = scenario.distances
    return ModelParams(
        dt=cfg.control_period_s, discount=cfg.discount, d_g=d.d_g, d_obs=d.d_obs,
        d_hum=cfg.d_hum if cfg.d_hum > 0 else d.d_hum,
        d_far=cfg.d_far if cfg.d_far > 0 else d.d_far,
        hand_radius=scenario.hand_radius,
        rewards=Rewards(goal=cfg.r_goal, obstacle=cfg.r_obs, human=cfg.r_hum, brake=cfg.r_sb,
                        time=cfg.r_t),
        human=HumanMotion(speed=cfg.model_human_speed, noise=cfg.model_human_noise))


def build_stack(cfg: PlannerConfig, *, scenario=None, robot=None, roadmap=None, arrays=None,
                log: Callable[[str], Any] = lambda _m: None, warm_up: bool = True) -> PlannerStack:
    """The planner for `cfg`. Scenario, robot, roadmap and the model's roadmap arrays are
    loaded (the roadmap from its cache, built when missing) unless given, so a batch of
    episodes shares them."""
    from hrc_planner.despot.solver import DespotConfig
    from hrc_planner.pomdp.hrc_model import HrcModel, RoadmapArrays
    from hrc_planner.pomdp.planners import make_planner
    from hrc_prm.roadmap import load_or_build
    from hrc_prm.robot import RobotModel
    from hrc_prm.scenario import load_scenario

    sc = scenario if scenario is not None else load_scenario(cfg.scenario)
    robot = robot if robot is not None else RobotModel.for_scenario(sc)
    if roadmap is None:
        roadmap = load_or_build(sc, robot, n_prm=cfg.n_prm, k=cfg.k, seed=cfg.roadmap_seed,
                                cache_dir=cfg.cache_dir or None, log=log)
    if arrays is None:
        arrays = RoadmapArrays.from_roadmap(roadmap, robot, sc)
    rules = cfg.rules
    model = HrcModel(arrays, [h.start for h in sc.humans], [h.dropoff for h in sc.humans],
                     model_params(cfg, sc), **rules.model_options())
    if warm_up:
        log(f"model kernels ready in {model.warm_up():.1f} s (compiled on the first run, "
            f"then cached)")
    planner = make_planner(
        cfg.algorithm, model, roadmap,
        config=DespotConfig(num_scenarios=cfg.num_scenarios, search_depth=cfg.search_depth,
                            pruning=cfg.pruning, default_fallback=rules.default_fallback),
        time_budget=cfg.time_budget_s or None, max_trials=cfg.trials_per_step or None,
        num_particles=cfg.num_particles, seed=cfg.seed, lookahead_steps=cfg.lookahead_steps)
    return PlannerStack(cfg, sc, robot, roadmap, model, planner)
