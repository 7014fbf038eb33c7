"""The human core without DDS: straight reaches, grasps, retargeting, erratic switches, seeds."""
import numpy as np
import pytest

from hrc_sim.human import (CARRY, GRASP, IDLE, REACH, HumanModel, HumanParams, derive_seed)

GOALS = {"can_0": (0.5, 0.2, 0.85), "can_1": (0.6, -0.1, 0.85), "can_2": (0.4, 0.0, 0.85)}
START = (1.1, 0.0, 1.0)
DROP = (1.2, 0.4, 0.9)


def simulate(model, remaining, dt=0.01, t_max=60.0, take=True):
    """Minimal world: a can goes when the hand is within grasp_distance of it."""
    remaining = list(remaining)
    trace = []
    t = 0.0
    while t < t_max:
        p = model.step(dt, remaining)
        trace.append((t, p.copy(), model.phase, model.goal_id))
        if take:
            for cid in list(remaining):
                if np.linalg.norm(np.asarray(GOALS[cid]) - p) <= model.params.grasp_distance:
                    remaining.remove(cid)
        if not remaining and model.phase == IDLE:
            break
        t += dt
    return trace, remaining


def test_clears_all_cans_and_carries_each_to_dropoff():
    m = HumanModel("human", START, DROP, GOALS, HumanParams(speed=0.8, noise=0.01), seed=3)
    trace, remaining = simulate(m, GOALS)
    assert remaining == []
    assert sorted(m.collected) == sorted(GOALS)
    phases = [ph for _, _, ph, _ in trace]
    assert {REACH, GRASP, CARRY, IDLE} <= set(phases)
    assert np.linalg.norm(m.position - np.asarray(DROP)) <= m.params.dropoff_tolerance + 0.01


def test_reach_is_a_straight_line_at_the_set_speed_without_noise():
    speed = 0.5
    m = HumanModel("human", START, DROP, {"can_0": GOALS["can_0"]},
                   HumanParams(speed=speed, noise=0.0), seed=0)
    dt = 0.01
    pts = []
    while m.phase != GRASP:
        pts.append(m.step(dt, ["can_0"]))
        assert len(pts) < 1000
    pts = np.array(pts)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.allclose(steps[:-1], speed * dt, atol=1e-9)
    direction = np.asarray(GOALS["can_0"]) - np.asarray(START)
    direction /= np.linalg.norm(direction)
    off_line = np.linalg.norm(np.cross(pts - np.asarray(START), direction), axis=1)
    assert off_line.max() < 1e-9


def test_noise_is_gaussian_with_the_stated_scale():
    noise, dt = 0.02, 0.01
    m = HumanModel("human", START, DROP, {"can_0": (5.0, 0.0, 1.0)},
                   HumanParams(speed=0.5, noise=noise), seed=1)
    pts = np.array([m.step(dt, ["can_0"]) for _ in range(400)])
    d = np.diff(pts, axis=0)
    lateral = d[:, 1:]  # the reach is along x from (1.1, 0, 1.0)-ish: y, z are pure noise+drift
    std = lateral.std(axis=0)
    assert np.allclose(std, noise * np.sqrt(dt), rtol=0.15)


def test_same_seed_same_episode_and_different_seed_differs():
    def run(seed):
        m = HumanModel("human", START, DROP, GOALS, HumanParams(speed=1.0), seed=seed)
        trace, _ = simulate(m, GOALS)
        return np.array([p for _, p, _, _ in trace]), m.collected
    a, order_a = run(7)
    b, order_b = run(7)
    assert np.array_equal(a, b) and order_a == order_b
    orders = {tuple(run(s)[1]) for s in range(8)}
    assert len(orders) > 1, "the order of cans must depend on the seed"


def test_retargets_when_its_can_is_taken_by_someone_else():
    m = HumanModel("human", START, DROP, GOALS, HumanParams(speed=0.5, noise=0.0), seed=0)
    remaining = list(GOALS)
    m.step(0.01, remaining)
    first = m.goal_id
    assert m.phase == REACH and first in GOALS
    remaining.remove(first)  # the robot takes it while the hand is far away
    m.step(0.01, remaining)
    assert m.phase == REACH and m.goal_id != first and m.goal_id in remaining
    assert m.retargets == 1 and first not in m.collected


def test_erratic_mode_switches_goal_mid_reach():
    p = HumanParams(speed=1.0, noise=0.0, erratic_switch_prob=1.0)
    m = HumanModel("human", START, DROP, GOALS, p, seed=2)
    remaining = list(GOALS)
    goals_seen = []
    for _ in range(200):
        m.step(0.01, remaining)
        if m.phase == REACH and (not goals_seen or goals_seen[-1] != m.goal_id):
            goals_seen.append(m.goal_id)
        if m.phase == GRASP:
            break
    assert m.switches >= 1 and len(goals_seen) >= 2
    calm = HumanModel("human", START, DROP, GOALS, HumanParams(speed=1.0), seed=2)
    simulate(calm, GOALS)
    assert calm.switches == 0


def test_linger_and_start_delay_are_honoured():
    p = HumanParams(speed=0.5, noise=0.0, linger=0.5, start_delay=0.3)
    m = HumanModel("human", START, DROP, {"can_0": GOALS["can_0"]}, p, seed=0)
    dt = 0.01
    for _ in range(29):
        m.step(dt, ["can_0"])
    assert m.phase == IDLE and np.allclose(m.position, START)
    t_grasp = []
    t = 0.29
    while m.phase != CARRY:
        m.step(dt, ["can_0"])
        t += dt
        if m.phase == GRASP:
            t_grasp.append(t)
    assert len(t_grasp) * dt == pytest.approx(0.5, abs=0.02)


def test_large_steps_give_the_same_path_end_as_small_ones_without_noise():
    p = HumanParams(speed=0.5, noise=0.0, linger=0.1, drop_pause=0.1)
    a = HumanModel("human", START, DROP, {"can_0": GOALS["can_0"]}, p, seed=0)
    b = HumanModel("human", START, DROP, {"can_0": GOALS["can_0"]}, p, seed=0)
    for _ in range(100):
        a.step(0.01, ["can_0"])
    for _ in range(10):
        b.step(0.1, ["can_0"])
    assert np.allclose(a.position, b.position, atol=1e-9) and a.phase == b.phase


@pytest.mark.parametrize("bad", [dict(speed=0.0), dict(noise=-1.0), dict(linger=float("nan")),
                                 dict(erratic_switch_prob=1.5)])
def test_bad_params_are_rejected(bad):
    with pytest.raises(ValueError):
        HumanModel("human", START, DROP, GOALS, HumanParams(**bad))


def test_bad_geometry_and_dt_are_rejected():
    with pytest.raises(ValueError):
        HumanModel("human", (0, 0, float("nan")), DROP, GOALS)
    m = HumanModel("human", START, DROP, GOALS)
    with pytest.raises(ValueError):
        m.step(float("inf"), list(GOALS))


def test_derived_seeds_differ_per_hand_and_are_stable():
    assert derive_seed(0, 0) == derive_seed(0, 0)
    assert len({derive_seed(0, i) for i in range(4)} | {derive_seed(1, 0)}) == 5


@pytest.mark.parametrize("motion", ["straight", "minjerk"])
def test_preview_is_the_persons_own_future_and_leaves_them_unchanged(motion):
    """What a clairvoyant planner is told: the same noise and choices as the person then
    makes with the table as it is (its own takes removed), one point per `every` steps."""
    m = HumanModel("h", START, DROP, GOALS, HumanParams(noise=0.01, motion=motion), seed=5)
    m.step(0.3, list(GOALS))
    ahead = m.preview(0.02, 300, list(GOALS), every=5)
    assert len(ahead) == 60
    trace, _ = simulate(m, list(GOALS), dt=0.02, t_max=300 * 0.02 - 1e-9)
    assert [p.phase for p in ahead] == [trace[5 * k + 4][2] for k in range(60)]
    assert all(np.allclose(p.position, trace[5 * k + 4][1], atol=1e-12) for k, p in enumerate(ahead))
    taken = [p.taken for p in ahead if p.taken]
    assert taken and taken[0] in GOALS and len(set(taken)) == len(taken)
    # previewing did not move the person or draw from their random streams
    twin = HumanModel("h", START, DROP, GOALS, HumanParams(noise=0.01, motion=motion), seed=5)
    twin.step(0.3, list(GOALS))
    assert np.allclose(twin.preview(0.02, 300, list(GOALS), every=5)[-1].position,
                       ahead[-1].position, atol=1e-12)
