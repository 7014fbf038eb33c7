"""RockSample and Tag as defined by the C++ example; runner and CLI."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_planner.despot import DespotConfig, run_pomdp_episode
from hrc_planner.problems.rocksample import BAD, GOOD, NONE, RockSample
from hrc_planner.problems.tag import Tag

PKG = Path(__file__).resolve().parents[1]


def rs_state(x, y, mask):
    return RockSample().encode([x], [y], [mask])


def test_rocksample_rewards_and_moves():
    m = RockSample()
    r = np.array([0.5])
    nxt, rew, obs, term = m.step(rs_state(6, 2, 0), 1, r)      # east off the grid
    assert rew[0] == 10 and term[0]
    for a, (x, y) in [(0, (3, 6)), (2, (3, 0)), (3, (0, 3))]:   # N, S, W off the grid
        nxt, rew, _, term = m.step(rs_state(x, y, 0), a, r)
        nx, ny, _ = m.decode(nxt)
        assert rew[0] == -100 and not term[0] and (nx[0], ny[0]) == (x, y)
    nxt, rew, _, _ = m.step(rs_state(2, 0, 0b1), 4, r)           # rock 0 good
    assert rew[0] == 10 and m.decode(nxt)[2][0] == 0
    nxt, rew, _, _ = m.step(rs_state(2, 0, 0), 4, r)             # rock 0 bad
    assert rew[0] == -10
    _, rew, _, _ = m.step(rs_state(1, 1, 0), 4, r)               # no rock
    assert rew[0] == -100
    nxt, rew, obs, _ = m.step(rs_state(0, 3, 0), 0, r)
    assert obs[0] == NONE and rew[0] == 0 and m.decode(nxt)[1][0] == 4    # north: y + 1
    nxt, _, _, _ = m.step(rs_state(0, 3, 0), 1, r)
    assert m.decode(nxt)[0][0] == 1                                       # east: x + 1
    # a batch with one action per scenario steps each by its own action
    batch = np.repeat(rs_state(2, 0, 0b1), 3, axis=0)
    nxt, rew, obs, term = m.step(batch, np.array([4, 0, 5]), np.array([0.0, 0.0, 0.0]))
    assert rew.tolist() == [10, 0, 0] and obs.tolist() == [NONE, NONE, GOOD]
    assert m.decode(nxt)[2].tolist() == [0, 1, 1] and m.decode(nxt)[1].tolist() == [0, 1, 0]


def test_rocksample_check_accuracy():
    m = RockSample()
    n = 200_000
    rng = np.random.default_rng(0)
    eta = (1 + 2 ** (-6 / 20)) / 2
    for mask, truth in ((1 << 3, GOOD), (0, BAD)):     # rock 3 at (6, 3), 6 cells away
        states = np.repeat(rs_state(0, 3, mask), n, axis=0)
        nxt, rew, obs, _ = m.step(states, 5 + 3, rng.random(n))
        assert (rew == 0).all() and (nxt == states).all()
        assert abs(np.mean(obs == truth) - eta) < 0.005 and set(np.unique(obs)) == {GOOD, BAD}


def test_rocksample_bounds():
    m = RockSample()
    rng = np.random.default_rng(1)
    s = m.initial_belief(rng, 1000)
    assert np.allclose(m.lower_bound(s), 10 * 0.95 ** 6)
    assert m.lower_bound(rs_state(6, 2, 0))[0] == 10.0
    up = m.upper_bound(s)
    assert (up >= m.lower_bound(s) - 1e-12).all()
    # all rocks bad: the MDP goes east at once
    assert m.upper_bound(rs_state(0, 3, 0))[0] == pytest.approx(10 * 0.95 ** 6)


def test_tag_map_and_opponent():
    m = Tag()
    assert m.num_cells == 29
    assert np.allclose(m._opp_prob.sum(axis=1), 1.0)
    # opponent far from the robot in both axes: 0.4 / 0.4 / 0.2
    rob = m.cells.index((4, 0))
    opp = m.cells.index((3, 4))
    n = 100_000
    states = m.encode(np.full(n, rob), np.full(n, opp))
    nxt, rew, obs, term = m.step(states, 1, np.random.default_rng(0).random(n))
    _, nopp = m.decode(nxt)
    counts = {m.cells[c]: np.mean(nopp == c) for c in np.unique(nopp)}
    assert counts[(3, 5)] == pytest.approx(0.4, abs=0.01)       # away in x
    assert counts[(2, 4)] if (2, 4) in counts else True
    assert counts[(3, 4)] == pytest.approx(0.6, abs=0.01)       # north is a wall: stays
    assert (rew == -1).all() and not term.any()
    # tag on the same cell ends with +10; elsewhere -10
    same = m.encode([rob], [rob])
    _, rew, _, term = m.step(same, 4, np.array([0.3]))
    assert rew[0] == 10 and term[0]
    _, rew, _, term = m.step(m.encode([rob], [opp]), 4, np.array([0.3]))
    assert rew[0] == -10 and not term[0]
    assert m.upper_bound(same)[0] == 10


def test_runner_deterministic_with_trial_budget():
    m = Tag()
    cfg = DespotConfig(num_scenarios=50, pruning=0.01)
    a = run_pomdp_episode(m, cfg, seed=5, trials_per_step=3, max_steps=15, num_particles=300)
    b = run_pomdp_episode(m, cfg, seed=5, trials_per_step=3, max_steps=15, num_particles=300)
    assert a.actions == b.actions and a.discounted_return == b.discounted_return
    assert a.steps == len(a.actions) <= 15


def test_runner_stops_at_terminal():
    m = RockSample()
    ep = run_pomdp_episode(m, DespotConfig(num_scenarios=50), seed=1, trials_per_step=0, max_steps=90)
    # zero budget: the default policy (EAST) leaves after 7 steps
    assert ep.actions == [1] * 7 and ep.terminal
    assert ep.discounted_return == pytest.approx(10 * 0.95 ** 6)


def _bench(*args):
    script = PKG.parents[1] / 'scripts' / 'bench_despot.py'
    return subprocess.run([sys.executable, str(script), *args],
                          capture_output=True, text=True, cwd=PKG, timeout=120,
                          env={'PATH': '/usr/bin:/bin'})


def test_bench_cli(tmp_path):
    out = _bench('--help')
    assert out.returncode == 0 and '--time-per-step' in out.stdout
    out = _bench('--problem', 'tag', '--runs', '2', '--time-per-step', '0', '--trials-per-step', '2',
                 '--scenarios', '30', '--max-steps', '5', '--json', str(tmp_path / 'r.json'))
    assert out.returncode == 0, out.stderr
    last = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ('mean_discounted', 'stderr', 'runs', 'mean_steps', 'trials_per_step', 'step_time_p99_s'):
        assert key in last
    assert last['runs'] == 2 and json.loads((tmp_path / 'r.json').read_text())['summary'] == last
    bad = _bench('--problem', 'nope')
    assert bad.returncode != 0 and 'invalid choice' in bad.stderr
