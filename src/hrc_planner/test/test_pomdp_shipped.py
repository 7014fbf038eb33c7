"""A model built with its defaults is the shipped one: what build_stack makes of
config/planner.yaml, for every algorithm, with no setting changed after construction."""
import dataclasses

import numpy as np
import pytest

from hrc_planner.config import PlannerConfig, build_stack, model_params
from hrc_planner.pomdp.decision_rules import DecisionRules
from hrc_planner.pomdp.hrc_model import HrcModel, ModelParams


@pytest.fixture(scope="module")
def shipped():
    return build_stack(PlannerConfig.shipped(), warm_up=False)


def bare(stack):
    """The model of `stack` rebuilt from its roadmap and parameters, rules left to default."""
    sc = stack.scenario
    return HrcModel(stack.model.rm, [h.start for h in sc.humans], [h.dropoff for h in sc.humans],
                    model_params(stack.config, sc))


def states(m, n=64, seed=0):
    """Arm anywhere on the roadmap at any speed, hands near the arm or anywhere on the table."""
    rng = np.random.default_rng(seed)
    L = m.layout
    x = np.zeros((n, L.width))
    x[:, L.U] = x[:, L.V] = rng.integers(0, len(m.rm.nodes), n)
    x[:, L.SPEED] = rng.random(n)
    x[:, L.HEADING] = rng.integers(-1, m.n_cans, n)
    x[:, L.cans] = rng.random((n, m.n_cans)) < 0.8
    ee = m.ee_position(x)
    for h in range(m.n_humans):
        x[:, L.hand(h)] = ee + rng.uniform(-0.4, 0.4, (n, 3))
        x[:, L.goal(h)] = rng.integers(0, m.n_cans, n)
        x[:, L.phase(h)] = rng.integers(0, 4, n)
        x[:, L.timer(h)] = rng.uniform(0.0, 0.4, n)
    return x


def same_kernel_inputs(m, ref):
    """Everything the compiled kernels get from the two models is equal."""
    for name in ("_cols", "_step_params", "_race_params"):      # kernels.record arrays
        a, b = getattr(m, name), getattr(ref, name)
        assert a.dtype == b.dtype and a.tolist() == b.tolist(), name
    assert np.array_equal(m._human_cols, ref._human_cols)
    for name, p, q in zip(m._tables._fields, m._tables, ref._tables):
        assert np.array_equal(p, q), name


def test_the_default_rules_are_the_shipped_ones(shipped):
    assert PlannerConfig.shipped().rules == DecisionRules()
    assert shipped.model.rules == DecisionRules()
    assert shipped.planner.config.default_fallback == DecisionRules().default_fallback


def test_the_default_model_parameters_are_the_shipped_ones_but_the_scenarios_distances(shipped):
    sc = shipped.scenario
    d = sc.distances
    assert model_params(shipped.config, sc) == dataclasses.replace(
        ModelParams(), d_g=d.d_g, d_obs=d.d_obs, d_hum=d.d_hum, d_far=d.d_far,
        hand_radius=sc.hand_radius)


def test_a_bare_model_is_the_shipped_model(shipped):
    m, ref = bare(shipped), shipped.model
    assert m.rules == ref.rules and m.p == ref.p
    same_kernel_inputs(m, ref)
    x = states(m)
    rnd = np.random.default_rng(1).random(len(x))
    for a in range(m.num_actions):
        for p, q in zip(m.step_blocked(x, a, rnd), ref.step_blocked(x, a, rnd)):
            assert np.array_equal(p, q)
        assert np.array_equal(m.shield_filter(x, np.full(len(x), a)),
                              ref.shield_filter(x, np.full(len(x), a)))
    for name in ("leaf_lower_bound", "lower_bound", "upper_bound", "default_action", "observe"):
        assert np.array_equal(getattr(m, name)(x), getattr(ref, name)(x)), name
    # the shield does block moves on these states, so the comparison covers it
    blocked = np.concatenate([m.step_blocked(x, a, rnd)[4] for a in range(m.num_actions)])
    assert blocked.any() and not blocked.all()


@pytest.mark.parametrize("algorithm", ["despot", "oracle", "greedy", "predict_then_act"])
def test_every_planner_runs_on_the_model_as_built(shipped, algorithm):
    """The planner constructors leave the model alone: every algorithm plans on the model
    build_stack made with the config's rules."""
    stack = build_stack(shipped.config.replace(algorithm=algorithm), scenario=shipped.scenario,
                        robot=shipped.robot, roadmap=shipped.roadmap, arrays=shipped.model.rm,
                        warm_up=False)
    m = stack.model
    assert stack.planner.model is m
    assert m.rules == DecisionRules()
    fresh = bare(stack)
    assert vars(m).keys() == vars(fresh).keys()
    same_kernel_inputs(m, fresh)


def test_the_config_rules_reach_the_model(shipped):
    rules = DecisionRules(shield_relative=False, shield_band_escape=True, commit_heading=False,
                          shield_stopping=False, stopping_margin=0.05)
    cfg = shipped.config.replace(**dataclasses.asdict(rules))
    stack = build_stack(cfg, scenario=shipped.scenario, robot=shipped.robot,
                        roadmap=shipped.roadmap, arrays=shipped.model.rm, warm_up=False)
    m = stack.model
    assert m.rules == rules
    prm = m._step_params[0]
    assert (prm["shield_relative"], prm["shield_band_escape"], prm["shield_stopping"]) == (
        False, True, False)
    assert prm["stop_d_hum"] == pytest.approx(m.p.d_hum + 0.05)
    assert not m._race_params[0]["commit_heading"]
