"""The person who reacts to the arm (hrc_sim.reaction) in the human core, without DDS."""
import numpy as np
import pytest

from hrc_sim.human import GRASP, REACH, HumanModel, HumanParams
from hrc_sim.reaction import (REACTION_PRESETS, ArmView, ArmWatcher, ReactionParams, claimed,
                              reaction_params, speed_factor)

GOALS = {"can_0": (0.5, 0.2, 0.85), "can_1": (0.6, -0.1, 0.85), "can_2": (0.4, 0.0, 0.85)}
START = (1.1, 0.0, 1.0)
DROP = (1.2, 0.4, 0.9)
FAR = ArmView(np.array([[-1.0, 0.0, 2.0]]), np.array([-1.0, 0.0, 2.0]), np.zeros(3))


def arm_at(*points, tcp=None, v=(0.0, 0.0, 0.0)):
    pts = np.array(points, dtype=float).reshape(-1, 3)
    return ArmView(pts, np.asarray(tcp if tcp is not None else pts[-1], float), np.asarray(v, float))


def hand(reaction="typical", seed=0, goals=GOALS, **over):
    return HumanModel("human", START, DROP, goals, HumanParams(speed=0.5, noise=0.0), seed=seed,
                      reaction=reaction_params(reaction, **over))


def run(model, arm, remaining, steps, dt=0.02):
    pts = []
    for _ in range(steps):
        pts.append(model.step(dt, remaining, arm))
    return np.array(pts)


def test_an_oblivious_person_moves_exactly_as_without_an_arm():
    ref = HumanModel("human", START, DROP, GOALS, HumanParams(noise=0.02), seed=4)
    obl = HumanModel("human", START, DROP, GOALS, HumanParams(noise=0.02), seed=4,
                     reaction=reaction_params("oblivious"))
    near = arm_at(START)                         # an arm at the hand changes nothing
    a = [ref.step(0.02, list(GOALS)) for _ in range(300)]
    b = [obl.step(0.02, list(GOALS), near) for _ in range(300)]
    assert np.array_equal(np.array(a), np.array(b))
    assert obl.waited_s == 0.0 and obl.rechosen == 0


def test_speed_falls_with_the_arm_distance_and_stops_inside_the_stop_distance():
    r = reaction_params("typical")
    p = np.array([0.0, 0.0, 1.0])
    f = [speed_factor(arm_at(p + [d, 0.0, 0.0]), p, r) for d in (0.1, 0.21, 0.3, 0.44, 0.5)]
    assert f[0] == 0.0 and f[-1] == 1.0
    assert r.min_speed_factor <= f[1] < f[2] < f[3] < 1.0


def test_the_hand_slows_near_the_arm_and_keeps_its_speed_far_from_it():
    free, slowed = hand(), hand()
    side = np.asarray(START) + np.array([0.0, 0.3, 0.0])     # 0.3 m beside the hand's start
    a = run(free, FAR, ["can_2"], 20)
    b = run(slowed, arm_at(side, v=(0.2, 0.0, 0.0)), ["can_2"], 20)   # a moving arm
    travelled = lambda pts: float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    assert travelled(b) < 0.8 * travelled(a)
    assert slowed.slowed_s > 0.0 and free.slowed_s == 0.0 and free.waited_s == 0.0


def test_the_hand_waits_while_the_arm_is_at_its_can_and_then_may_pick_another():
    m = hand(patience_s=0.5, rechoose_prob=1.0, target_clear_m=0.15)
    m.step(0.001, list(GOALS), FAR)
    target = m.goal_id
    at_can = arm_at(np.asarray(GOALS[target]) + [0.0, 0.0, 0.05])
    for _ in range(400):                         # walk up to the can: the arm is on it
        m.step(0.02, list(GOALS), at_can)
        if m.goal_id != target:
            break
    assert m.goal_id != target and m.rechosen == 1
    assert m.waited_s == pytest.approx(0.5, abs=0.05)
    assert m.phase == REACH


def test_a_patient_person_without_rechoosing_waits_until_the_arm_leaves():
    m = hand(patience_s=0.2, rechoose_prob=0.0)
    m.step(0.001, ["can_1"], FAR)
    # the arm at work over the can (its tool moving)
    at_can = arm_at(np.asarray(GOALS["can_1"]) + [0.0, 0.0, 0.1], v=(0.0, 0.1, 0.0))
    run(m, at_can, ["can_1"], 300)
    assert m.phase == REACH and m.goal_id == "can_1" and m.waited_s > 2.0
    for _ in range(300):                         # the arm leaves: the hand takes its can
        m.step(0.02, ["can_1"], FAR)
        if m.phase == GRASP:
            break
    assert m.phase == GRASP and m.rechosen == 0


def test_out_of_patience_a_person_reaches_past_an_arm_that_stands_at_their_can():
    # The only can, the arm standing over it: waiting would never end (the arm waits too).
    m = hand(patience_s=0.5, rechoose_prob=0.5)
    m.step(0.001, ["can_1"], FAR)
    standing = arm_at(np.asarray(GOALS["can_1"]) + [0.0, 0.0, 0.1])
    for _ in range(400):
        m.step(0.02, ["can_1"], standing)
        if m.phase == GRASP:
            break
    assert m.phase == GRASP and m.rechosen == 0
    assert 0.5 - 0.05 <= m.waited_s <= 1.0
    # the same arm moving over the can keeps the person waiting
    w = hand(patience_s=0.5, rechoose_prob=0.5)
    w.step(0.001, ["can_1"], FAR)
    run(w, arm_at(np.asarray(GOALS["can_1"]) + [0.0, 0.0, 0.1], v=(0.0, 0.1, 0.0)), ["can_1"], 400)
    assert w.phase == REACH and w.waited_s > 5.0


def test_a_can_the_arm_is_about_to_take_is_left_to_it():
    tcp = np.asarray(GOALS["can_0"]) + [0.0, 0.0, 0.1]
    for seed in range(12):                       # every seed's draw avoids can_0
        m = hand(seed=seed)
        m.step(0.01, list(GOALS), arm_at(tcp))
        assert m.goal_id != "can_0"
    # heading for it counts too: the tool 0.45 m away, moving straight at can_1
    c1 = np.asarray(GOALS["can_1"])
    tcp = c1 + np.array([0.0, -0.45, 0.0])
    heading = arm_at(tcp, v=(c1 - tcp) / 0.45 * 0.3)
    assert claimed(heading, {k: np.asarray(v) for k, v in GOALS.items()}, GOALS,
                   reaction_params("typical")) == {"can_1"}


def test_a_straight_reach_steps_around_an_arm_ahead():
    goals = {"can_2": GOALS["can_2"]}
    mid = 0.5 * (np.asarray(START) + np.asarray(goals["can_2"])) + [0.0, 0.05, 0.0]
    plain = hand("typical", goals=goals, detour_gain=0.0, stop_distance_m=0.01, slow_distance_m=0.3)
    around = hand("typical", goals=goals, detour_gain=1.0, stop_distance_m=0.01, slow_distance_m=0.3)
    arm = arm_at(mid)
    a = run(plain, arm, ["can_2"], 150)
    b = run(around, arm, ["can_2"], 150)
    gap = lambda pts: float(np.min(np.linalg.norm(pts - mid, axis=1)))
    assert gap(b) > gap(a) + 0.02


def test_presets_and_validation():
    assert set(REACTION_PRESETS) == {"oblivious", "typical", "yielding", "assertive"}
    y, t, a = (reaction_params(n) for n in ("yielding", "typical", "assertive"))
    assert y.slow_distance_m > t.slow_distance_m > a.slow_distance_m
    assert y.patience_s < t.patience_s < a.patience_s
    assert y.rechoose_prob > t.rechoose_prob > a.rechoose_prob
    with pytest.raises(ValueError):
        reaction_params("shy")
    for bad in ({"stop_distance_m": 0.5}, {"min_speed_factor": 0.0}, {"rechoose_prob": 1.5},
                {"patience_s": float("nan")}):
        with pytest.raises(ValueError):
            reaction_params("typical", **bad)


def test_the_watcher_sees_the_robot_model_and_the_tool_speed():
    from hrc_prm.robot import RobotModel
    robot = RobotModel()
    w = ArmWatcher(robot)
    q0 = np.array([0.0, -1.2, 1.2, -1.5, -1.57, 0.0])
    first = w.look(q0, 0.0)
    assert np.allclose(first.tcp, robot.fk_ee(q0)) and np.allclose(first.tcp_velocity, 0.0)
    q1 = q0 + np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    second = w.look(q1, 0.5)
    assert np.allclose(second.tcp_velocity, (robot.fk_ee(q1) - robot.fk_ee(q0)) / 0.5)
    a, b, _ = robot.link_capsules(q1)
    assert second.distance(a[0]) == 0.0 and second.points.shape == (3 * len(a), 3)


def test_time_lost_is_zero_alone_and_at_least_the_wait_with_the_arm_in_the_way():
    def episode(block: bool, steps=4000, dt=0.02):
        m = hand(patience_s=100.0)              # waits, never re-chooses
        remaining = list(GOALS)
        for k in range(steps):
            # the arm moving right at the hand for 2 s, then gone
            a = arm_at(m.position, v=(0.2, 0.0, 0.0)) if block and 100 <= k < 200 else FAR
            m.step(dt, remaining, a)
            if m.carrying in remaining:
                remaining.remove(m.carrying)
            if not remaining and not m.carrying:
                break
        return m
    free = episode(False)
    assert sorted(free.collected) == sorted(GOALS)
    assert free.time_lost() == pytest.approx(0.0, abs=1e-9)
    m = episode(True)
    assert sorted(m.collected) == sorted(GOALS) and m.waited_s == pytest.approx(2.0, abs=0.03)
    assert m.time_lost() >= m.waited_s - 0.03


def test_a_standing_arm_stops_the_hand_only_when_the_hand_moves_toward_it():
    r = reaction_params("typical")
    p = np.array([0.0, 0.0, 1.0])
    standing = arm_at(p + [0.1, 0.0, 0.0])
    moving = arm_at(p + [0.1, 0.0, 0.0], v=(0.3, 0.0, 0.0))
    toward, away = np.array([1.0, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0])
    assert speed_factor(standing, p, r, toward) == 0.0
    assert speed_factor(standing, p, r, away) == 1.0       # it steps away from a standing arm
    assert speed_factor(moving, p, r, away) == 0.0         # a moving arm stops it either way
    assert speed_factor(standing, p, r) == 0.0             # no heading: as for a moving arm
