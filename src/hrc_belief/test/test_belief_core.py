"""The estimator's known cases, reset rules, numerics and prior (no DDS)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hrc_belief.goal_inference import DEFAULT_BETA, GoalInference, HumanBeliefs, InferenceParams

TWO = (["a", "b"], np.array([[0.5, -0.3, 0.8], [0.5, 0.3, 0.8]]))


def line(p, q, n):
    return [np.asarray(p) + (np.asarray(q) - np.asarray(p)) * k / n for k in range(n + 1)]


def test_straight_at_one_of_two_goals_rises_monotonically_toward_one():
    est = GoalInference(InferenceParams(beta=50.0, adapt_to_noise=False), *TWO)
    start = np.array([1.2, 0.0, 0.9])
    probs = []
    for k, p in enumerate(line(start, TWO[1][1], 14)[:-1]):
        probs.append(est.update(0.1 * k, p)[1])
    assert probs[0] == pytest.approx(0.5)
    assert all(b > a for a, b in zip(probs, probs[1:]))
    assert probs[-1] > 0.99
    assert est.most_likely() == "b"


def test_equidistant_hand_keeps_two_goals_equal():
    est = GoalInference(InferenceParams(), *TWO)
    for k, p in enumerate(line([1.2, 0.0, 0.9], [0.6, 0.0, 0.85], 12)):
        pr = est.update(0.1 * k, p)
        assert pr[0] == pytest.approx(pr[1], abs=1e-12)
        assert pr.sum() == pytest.approx(1.0)


def test_removing_a_goal_renormalises_over_the_rest():
    ids = ["a", "b", "c"]
    goals = np.array([[0.5, -0.3, 0.8], [0.5, 0.0, 0.8], [0.5, 0.3, 0.8]])
    est = GoalInference(InferenceParams(beta=20.0), ids, goals)
    for k, p in enumerate(line([1.2, 0.1, 0.9], [0.9, 0.2, 0.85], 5)):
        est.update(0.1 * k, p)
    before = est.belief()
    assert est.most_likely() == "c"
    est.set_goals(["b", "c"], goals[1:])         # "a" (unlikely, far from the hand) goes
    after = est.belief()
    assert sum(after.values()) == pytest.approx(1.0)
    ratio = before["c"] / before["b"]
    assert after["c"] / after["b"] == pytest.approx(ratio, rel=1e-9)   # same evidence, renormalised
    assert est.last_reset_reason == "start"      # not a new reach


def test_removing_the_likely_target_restarts_the_reach():
    est = GoalInference(InferenceParams(beta=20.0), *TWO)
    for k, p in enumerate(line([1.2, 0.0, 0.9], [0.9, 0.15, 0.85], 5)):
        est.update(0.1 * k, p)
    assert est.most_likely() == "b"
    est.set_goals(["a"], TWO[1][:1])             # the robot took "b"
    assert est.last_reset_reason == "target_removed"
    assert est.probabilities.tolist() == [1.0]


def test_new_reach_after_a_drop_off_does_not_inherit_the_old_belief():
    ids = ["a", "b", "c"]
    goals = np.array([[0.45, -0.3, 0.84], [0.45, 0.3, 0.84], [0.6, 0.0, 0.84]])
    est = GoalInference(InferenceParams(), ids, goals)
    t = 0.0
    path = line([1.2, 0.0, 0.9], goals[1], 16)
    for p in path:                               # reach for b
        est.update(t, p)
        t += 0.1
    assert est.most_likely() == "b"
    est.set_goals(["a", "c"], goals[[0, 2]])     # the hand takes b: grasp, belief = prior
    assert est.last_reset_reason == "grasp"
    for _ in range(3):                           # linger
        est.update(t, path[-1])
        t += 0.1
    drop = np.array([1.25, -0.45, 0.85])
    for p in line(path[-1], drop, 16)[1:]:       # carry toward the drop-off (near a's side)
        est.update(t, p)
        t += 0.1
    for _ in range(2):                           # pause at the drop-off
        est.update(t, drop)
        t += 0.1
    assert est.last_reset_reason == "rest"
    assert np.allclose(est.probabilities, [0.5, 0.5])
    # first step of the next reach, toward c: already c, nothing left of the carry
    step = drop + (goals[2] - drop) / np.linalg.norm(goals[2] - drop) * 0.05
    est.update(t, step)
    assert est.most_likely() == "c"
    assert np.allclose(est.p0, drop)


def test_turning_around_resets_p0_at_the_turning_point():
    est = GoalInference(InferenceParams(), *TWO)
    t = 0.0
    out = line([1.2, 0.0, 0.9], [0.8, -0.2, 0.85], 8)
    for p in out:
        est.update(t, p)
        t += 0.1
    assert est.most_likely() == "a"
    back = out[-1] + np.array([0.05, 0.03, 0.0])
    est.update(t, back)
    assert est.last_reset_reason == "turn"
    assert np.allclose(est.p0, out[-1])


def test_data_gap_starts_a_new_reach():
    est = GoalInference(InferenceParams(stale_timeout_s=0.5), *TWO)
    for k, p in enumerate(line([1.2, 0.0, 0.9], [0.8, 0.2, 0.85], 6)):
        est.update(0.1 * k, p)
    est.update(5.0, [0.8, 0.2, 0.85])
    assert est.last_reset_reason == "gap"
    assert np.allclose(est.probabilities, 0.5)


def test_long_trajectories_and_far_goals_stay_finite():
    rng = np.random.default_rng(3)
    ids = [f"g{i}" for i in range(24)]
    goals = np.vstack([rng.uniform(-1, 1, (23, 3)), [[1e5, 0.0, 0.0]]])   # one goal 100 km away
    est = GoalInference(InferenceParams(beta=1e5, rest_speed=0.0, turn_cos=-1.0),
                        ids, goals)             # no resets: one 20 000-point reach
    p = np.zeros(3)
    for k in range(20000):                      # 20 000 points, ~1 km of back-and-forth motion
        p = p + rng.normal(0, 0.05, 3)
        pr = est.update(0.01 * k, p)
        assert np.all(np.isfinite(pr))
    assert pr.sum() == pytest.approx(1.0)
    assert est.path_length > 1000
    assert np.all(np.isfinite(est.cost()))
    # a hand running straight at the far goal for 1 km
    est2 = GoalInference(InferenceParams(beta=1e4), ids, goals)
    for k, p in enumerate(line([0, 0, 0], [1000.0, 0, 0], 2000)):
        pr = est2.update(0.1 * k, p)
    assert np.all(np.isfinite(pr)) and est2.most_likely() == "g23"


def test_prior_shifts_the_belief_and_defaults_to_uniform():
    est = GoalInference(InferenceParams(), *TWO, prior={"a": 3.0})
    est.update(0.0, [1.2, 0.0, 0.9])
    assert est.probabilities.tolist() == pytest.approx([0.75, 0.25])
    est.set_prior(None)
    assert est.probabilities.tolist() == pytest.approx([0.5, 0.5])
    with pytest.raises(ValueError):
        est.set_prior({"a": 0.0})


def test_goal_set_growing_and_shrinking():
    est = GoalInference(InferenceParams())
    assert est.update(0.0, [1.2, 0.0, 0.9]).size == 0
    est.set_goals(*TWO)
    assert est.probabilities.tolist() == [0.5, 0.5]
    est.set_goals(["a", "b", "c"], np.vstack([TWO[1], [[0.6, 0.0, 0.8]]]))
    assert est.probabilities.sum() == pytest.approx(1.0) and len(est.goal_ids) == 3
    est.set_goals([], np.zeros((0, 3)))
    assert est.update(0.1, [1.1, 0.0, 0.9]).size == 0


def test_stale_belief_decays_toward_the_prior():
    est = GoalInference(InferenceParams(stale_timeout_s=0.5, decay_tau_s=1.0), *TWO)
    for k, p in enumerate(line([1.2, 0.0, 0.9], [0.7, 0.25, 0.85], 8)):
        est.update(0.1 * k, p)
    fresh = est.probabilities[1]
    assert fresh > 0.99
    same, stale = est.decayed(0.3)
    assert not stale and same[1] == fresh
    values = [est.decayed(a)[0][1] for a in (0.6, 1.0, 2.0, 5.0, 30.0)]
    assert all(b < a for a, b in zip(values, values[1:]))
    assert values[1] == pytest.approx(0.5 + (fresh - 0.5) * math.exp(-0.5))
    assert values[-1] == pytest.approx(0.5, abs=1e-9)


def test_bad_input_raises_and_leaves_state():
    est = GoalInference(InferenceParams(), *TWO)
    est.update(1.0, [1.2, 0.0, 0.9])
    with pytest.raises(ValueError):
        est.update(1.1, [math.nan, 0.0, 0.9])
    with pytest.raises(ValueError):
        est.update(0.5, [1.1, 0.0, 0.9])
    with pytest.raises(ValueError):
        est.update(1.2, [1e308, 0.0, 0.9])          # finite, but its square is not
    with pytest.raises(ValueError):
        est.set_goals(["a"], [[1e300, 0.0, 0.0]])
    assert est.points_in_reach == 1 and est.t_last == 1.0 and est.goal_ids == ["a", "b"]
    with pytest.raises(ValueError):
        InferenceParams(beta=-1.0)


def test_paper_cost_includes_the_travelled_length():
    est = GoalInference(InferenceParams(), *TWO)
    pts = [[1.2, 0.0, 0.9], [1.1, 0.0, 0.9], [1.1, 0.1, 0.9]]
    for k, p in enumerate(pts):
        est.update(0.1 * k, p)
    g = TWO[1]
    expected = 0.2 + np.linalg.norm(g - pts[-1], axis=1) - np.linalg.norm(g - pts[0], axis=1)
    assert est.cost() == pytest.approx(expected)


def test_humans_are_independent():
    hb = HumanBeliefs(["left", "right"], InferenceParams(beta=30.0))
    hb.set_goals(*TWO)
    for k in range(6):
        hb.update("left", 0.1 * k, [1.2 - 0.1 * k, -0.05 * k, 0.9])
        hb.update("right", 0.1 * k, [1.2 - 0.1 * k, 0.05 * k, 0.9])
    assert hb["left"].most_likely() == "a" and hb["right"].most_likely() == "b"


def test_shipped_default_matches_the_node_config():
    from hrc_belief.params import load_defaults
    d = load_defaults()
    p = InferenceParams()
    assert d["beta"] == DEFAULT_BETA == p.beta
    for name in ("rest_speed", "rest_time_s", "turn_cos", "min_reach_m", "grasp_radius_m",
                 "stale_timeout_s", "decay_tau_s", "adapt_to_noise", "noise_ref", "noise_gain"):
        assert d[name] == getattr(p, name), name


@pytest.mark.parametrize("sigma", [0.01, 0.05])
def test_noise_estimate_tracks_the_hand_and_scales_beta(sigma):
    from hrc_belief.reach_model import HandModel, builtin_layout, simulate_episode
    lay = builtin_layout("default")
    ep = simulate_episode(lay.goal_ids, lay.goals, lay.starts[0], lay.dropoffs[0],
                          HandModel(noise=sigma), rng=2)
    est = GoalInference(InferenceParams(), lay.goal_ids, lay.goals)
    fixed = GoalInference(InferenceParams(adapt_to_noise=False), lay.goal_ids, lay.goals)
    for t, p in zip(ep.t, ep.hand):
        est.update(t, p)
        fixed.update(t, p)
    assert est.noise_estimate == pytest.approx(sigma, rel=0.35)
    assert est.beta_effective == pytest.approx(
        DEFAULT_BETA * min((0.01 / est.noise_estimate) ** 2, 4.0))
    assert fixed.beta_effective == DEFAULT_BETA and fixed.noise_estimate == 0.01
