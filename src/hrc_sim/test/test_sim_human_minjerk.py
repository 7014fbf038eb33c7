"""The second human model (not the planner's): curved minimum-jerk reaches that hesitate."""
import numpy as np
import pytest

from hrc_prm.scenario import load_scenario
from hrc_sim.world_episode import run_world_episode
from hrc_sim.human import REACH, HumanModel, HumanParams

GOALS = {"a": (1.0, 0.0, 0.8)}


def reach(params, seed=0, dt=0.01):
    m = HumanModel("h", (0.0, 0.0, 0.8), (0.0, 0.5, 0.8), GOALS, params, seed=seed)
    pts = [m.position.copy()]
    while m.phase != REACH or True:
        pts.append(m.step(dt, ["a"]))
        if m.carrying:
            break
        assert len(pts) < 10000
    return np.array(pts), m


def test_minjerk_reach_has_a_bell_shaped_speed_profile():
    pts, m = reach(HumanParams(motion="minjerk", curvature=0.0, noise=0.0, speed=0.5))
    v = np.linalg.norm(np.diff(pts, axis=0), axis=1) / 0.01
    moving = v[v > 0]
    # minimum jerk, rest to rest: peak 1.875 x the mean speed, slow at both ends
    assert moving.max() == pytest.approx(1.875 * 0.5, rel=0.02)
    assert moving[:3].max() < 0.1 and moving[-3:].max() < 0.2
    assert np.linalg.norm(pts[-1] - GOALS["a"]) <= m.params.grasp_distance
    # straight model: constant speed
    s, _ = reach(HumanParams(noise=0.0, speed=0.5))
    vs = np.linalg.norm(np.diff(s, axis=0), axis=1) / 0.01
    assert vs[vs > 0][:-1].max() == pytest.approx(0.5, rel=1e-6)


def test_curved_reaches_leave_the_straight_line_and_hesitant_ones_double_back():
    bows = []
    for seed in range(6):
        pts, _ = reach(HumanParams(motion="minjerk", curvature=0.3, noise=0.0), seed=seed)
        bows.append(np.abs(pts[:, 1]).max())   # the straight line is y = 0
    assert max(bows) > 0.05
    backs = 0
    for seed in range(10):
        pts, _ = reach(HumanParams(motion="minjerk", curvature=0.0, noise=0.0,
                                   hesitate_prob=1.0), seed=seed)
        to_goal = np.linalg.norm(pts - np.array(GOALS["a"]), axis=1)
        backs += int(np.max(np.diff(to_goal)) > 1e-4)
    assert backs == 10, "every hesitating reach goes back part of the way"
    a, _ = reach(HumanParams(motion="minjerk", curvature=0.3, hesitate_prob=0.5), seed=3)
    b, _ = reach(HumanParams(motion="minjerk", curvature=0.3, hesitate_prob=0.5), seed=3)
    assert np.array_equal(a, b)


def test_minjerk_humans_clear_the_table_in_the_same_order_as_straight_ones():
    s = load_scenario("default")
    a = run_world_episode(s, seed=2, human_params=HumanParams(speed=1.0))
    b = run_world_episode(s, seed=2, human_params=HumanParams(speed=1.0, motion="minjerk",
                                                        curvature=0.3, hesitate_prob=0.3))
    assert a.summary["done"] and b.summary["done"]
    assert [t["id"] for t in a.summary["taken"]] == [t["id"] for t in b.summary["taken"]]


def test_bad_minjerk_parameters_are_refused():
    for bad in (dict(motion="zigzag"), dict(curvature=-1.0), dict(hesitate_prob=1.5)):
        with pytest.raises(ValueError):
            HumanParams(**bad).validated()
