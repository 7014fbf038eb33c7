"""Root bounds bracket exactly computed values, for every trial budget."""

import numpy as np
import pytest

from hrc_planner.despot import Despot, DespotConfig
from hrc_planner.problems.chain import Chain
from hrc_planner.problems.tiger import Tiger

TOL = 1e-9


def sampled_optimum(model, states, scen, randoms, depth, K):
    """Optimal value of the scenario tree itself (what DESPOT bounds), by
    enumerating every action and observation branch."""
    if len(scen) == 0:
        return 0.0
    best = -np.inf
    for a in range(model.num_actions):
        nxt, rew, obs, term = model.step(states, a, randoms[scen, depth])
        value = model.discount ** depth * rew.sum() / K
        keep = ~term
        for o in np.unique(obs[keep]):
            m = keep & (obs == o)
            value += sampled_optimum(model, nxt[m], scen[m], randoms, depth + 1, K)
        best = max(best, value)
    return best


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_tiger_bounds_bracket_the_scenario_optimum(seed):
    model = Tiger(horizon=4)
    K = 40
    cfg = DespotConfig(num_scenarios=K, search_depth=10)
    belief = model.initial_belief(np.random.default_rng(99), 1000)
    exact = None
    last = None
    for trials in [0, 1, 2, 3, 5, 8, 13, 21, 50, 200, 2000]:
        solver = Despot(model, cfg)
        res = solver.search(belief, np.random.default_rng(seed), max_trials=trials)
        if exact is None:
            exact = sampled_optimum(model, solver.scenario_states, np.arange(K),
                                    solver.randoms, 0, K)
        st = res.stats
        assert st.root_lower <= exact + TOL, (trials, st)
        assert exact <= st.root_upper + TOL, (trials, st)
        if last is not None:   # more trials never loosen the bounds
            assert st.root_lower >= last.root_lower - TOL
            assert st.root_upper <= last.root_upper + TOL
        last = st
    # with enough trials the gap closes on the exact scenario optimum
    assert last.stop_reason == 'no_gap'
    assert abs(last.root_lower - exact) < 1e-6 and abs(last.root_upper - exact) < 1e-6


def test_tiger_scenario_optimum_near_true_value():
    """The scenario tree approximates the true POMDP (exact belief-space DP)."""
    model = Tiger(horizon=4)
    true_value = model.exact_value()
    K = 500
    solver = Despot(model, DespotConfig(num_scenarios=K, search_depth=10))
    res = solver.search(model.initial_belief(np.random.default_rng(5), 2000),
                        np.random.default_rng(6), max_trials=5000)
    assert res.stats.stop_reason == 'no_gap'
    # sampling error of K=500 scenarios on returns spanning ~110
    assert abs(res.stats.root_lower - true_value) < 3.0
    assert res.action == 0   # listening first is optimal at P(left) = 0.5


@pytest.mark.parametrize('n', [3, 6, 10])
def test_chain_bounds_bracket_exact_value_every_budget(n):
    model = Chain(n=n)
    exact = model.exact_value(0)
    belief = model.initial_belief(np.random.default_rng(0), 10)
    for trials in [0, 1, 2, 3, 4, 6, 10, 30, 100, 600]:
        res = Despot(model, DespotConfig(num_scenarios=20, search_depth=30)).search(
            belief, np.random.default_rng(1), max_trials=trials)
        assert res.stats.root_lower <= exact + TOL
        assert exact <= res.stats.root_upper + TOL
    # the optimistic upper bound makes DESPOT try every "stay" branch first
    # (2^(n-1) trials on this chain); then the gap closes on the exact value
    assert res.stats.stop_reason == 'no_gap'
    assert abs(res.stats.root_lower - exact) < 1e-9
    assert abs(res.stats.root_upper - exact) < 1e-9
    assert res.action == 1
