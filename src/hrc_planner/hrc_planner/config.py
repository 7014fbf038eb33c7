"""The planner's one configuration and the one factory that builds a planner from it.

`SPEC` (config/planner.spec.yaml) names every setting once: type, description, range or
choices; `config/planner.yaml` holds the shipped values. The planner node declares its ROS parameters from this table, and
the headless runner and the benchmarks build their planner through `build_stack` from a
`PlannerConfig` made of the same file, so what is measured is what ships. No rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

from hrc_common.params import check
from hrc_common.params import config_path as _config_path
from hrc_common.params import load_defaults, load_spec, spec_path
from hrc_planner.pomdp.decision_rules import DecisionRules

PACKAGE = "hrc_planner"
NODE = "planner"
SPEC = load_spec(spec_path(PACKAGE, NODE, __file__))   # config/planner.spec.yaml
PARAMS = {p.name: p for p in SPEC}
ALGORITHMS = PARAMS["algorithm"].choices
# Planners that need what only a simulation knows (the people's future): not for the node.
HEADLESS_ONLY = ("clairvoyant",)


def config_path():
    """config/planner.yaml: the installed share directory first, then the source tree."""
    return _config_path(PACKAGE, NODE, __file__)


def defaults() -> dict:
    """The shipped values of every parameter (config/planner.yaml)."""
    return load_defaults(config_path(), SPEC)


def coerce(name: str, value: Any) -> Any:
    """`value` as parameter `name`'s type, in its range or choices (UsageError, a ValueError,
    naming the parameter, otherwise)."""
    return PARAMS[name].coerce(value)


class PlannerConfig:
    """Every planner setting, read-only; attribute access (`cfg.trials_per_step`).

    `PlannerConfig.shipped(**changes)` is config/planner.yaml with `changes` applied: the one
    way the node, the runner and the benchmarks get their settings.
    """

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, Any]):
        missing = [k for k in PARAMS if k not in values]
        if missing:
            raise ValueError(f"planner parameters missing: {missing}")
        vals = check(SPEC, values)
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
        rewards=Rewards(goal=cfg.r_goal, person_goal=cfg.r_person_goal, obstacle=cfg.r_obs, human=cfg.r_hum, brake=cfg.r_sb,
                        time=cfg.r_t),
        human=HumanMotion(speed=cfg.model_human_speed, noise=cfg.model_human_noise,
                          reaction=cfg.model_human_reaction,
                          slow_distance=cfg.model_human_slow_distance_m,
                          stop_distance=cfg.model_human_stop_distance_m,
                          min_speed_factor=cfg.model_human_min_speed_factor,
                          target_clear=cfg.model_human_target_clear_m),
        ssm=cfg.model_safety_layer, ssm_leaf=cfg.model_safety_leaf,
        ssm_leaf_offset=cfg.model_safety_leaf_offset_m, ssm_leaf_slope=cfg.model_safety_leaf_slope_m,
        ssm_floor=cfg.model_safety_leaf_floor,
        ssm_human_speed=cfg.model_safety_human_speed,
        ssm_reaction_time=cfg.model_safety_reaction_time, ssm_margin=cfg.model_safety_margin)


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
                     model_params(cfg, sc), rules=rules)
    if warm_up:
        log(f"model kernels ready in {model.warm_up():.1f} s (compiled on the first run, "
            f"then cached)")
    planner = make_planner(
        cfg.algorithm, model, roadmap,
        config=DespotConfig(num_scenarios=cfg.num_scenarios, search_depth=cfg.search_depth,
                            pruning=cfg.pruning, default_fallback=rules.default_fallback),
        time_budget=cfg.time_budget_s or None, max_trials=cfg.trials_per_step or None,
        num_particles=cfg.num_particles, seed=cfg.seed, max_targets=cfg.max_targets)
    return PlannerStack(cfg, sc, robot, roadmap, model, planner)
