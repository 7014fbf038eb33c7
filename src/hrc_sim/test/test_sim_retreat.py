"""The evasive retreat (hrc_sim.retreat) in the world core, no DDS: a hand that walks into the
standing arm is avoided, the arm backs away only in separating directions, within its
limits and clear of the table, and the planner gets the arm back afterwards."""
import math

import numpy as np
import pytest

from hrc_prm.robot import JOINT_NAMES
from hrc_sim.retreat import Retreat, RetreatParams
from hrc_sim.world import CONTACT, RETREAT, World, WorldParams

NO_RETREAT = RetreatParams(enabled=False)
FAR = np.array([2.5, 2.5, 1.5])


@pytest.fixture(scope="module")
def grasp(scenario, robot):
    """The arm at its grasp of can_1: the TCP low over the table, where hands also go."""
    can = next(c for c in scenario.cans if c.id == "can_1")
    return np.asarray(robot.ik_grasp(can, scenario=scenario), float)


def walk_through(world, start, end, speed, steps, command=None):
    """Move the hand from start through end at `speed` (then it stays); the arm's joint
    velocities per step. `command(world, k)` may send trajectories on the way."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    length = float(np.linalg.norm(end - start))
    vs, scene_contacts = [world.joint_velocities], 0
    for k in range(steps):
        s = min(world.dt * k * speed / length, 1.0)
        world.set_hand("human", start + s * (end - start))
        if command is not None:
            command(world, k)
        res = world.step()
        scene_contacts += sum(1 for e in res.events if e.kind == CONTACT and e.agent_b != "human")
        vs.append(world.joint_velocities)
    return np.array(vs), scene_contacts


def hand_line(world, robot, q, direction, before=0.6, after=0.0):
    """A straight hand path along `direction` to the TCP at q (a hand reaching for the can
    the arm is grasping), `after` m beyond it."""
    tcp = np.asarray(robot.fk_ee(q), float)
    u = np.asarray(direction, float) / np.linalg.norm(direction)
    return tcp - before * u, tcp + after * u


@pytest.mark.parametrize("direction", [(-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (-1.0, 0.0, -0.6)],
                         ids=["from the front", "from the side", "from above"])
def test_a_hand_walking_into_the_standing_arm_is_avoided(scenario, robot, grasp, direction):
    start, end = hand_line(None, robot, grasp, direction)
    with World(scenario, params=WorldParams(retreat=NO_RETREAT, command_timeout_s=0)) as w:
        w.set_state(grasp)
        w.set_hand("human", FAR)
        walk_through(w, start, end, 0.5, 250)
        assert w.counts["contact"] >= 1, "the standing arm is in the hand's way"
    with World(scenario, params=WorldParams(command_timeout_s=0)) as w:
        w.set_state(grasp)
        w.set_hand("human", FAR)
        vs, scene_contacts = walk_through(w, start, end, 0.5, 250)
        kinds = [e.kind for e in w.events]
        assert RETREAT in kinds and CONTACT not in kinds
        assert w.min_separation > 0.0 and scene_contacts == 0
        assert float(np.min(robot.distance_to_scene(np.asarray(w.joint_positions)))) > 0.0
        acc = np.abs(np.diff(vs, axis=0)) / w.dt
        assert np.all(acc <= w.acceleration_limits * (1 + 1e-9))
        assert np.all(np.abs(vs) <= w.velocity_limits * (1 + 1e-9))
        assert robot.within_limits(np.asarray(w.joint_positions)[None])[0]
        assert not w.retreat.active and not w.moving, "it ends in a stop once the hand is past"


def test_commands_during_a_retreat_wait_and_the_planner_gets_the_arm_back(scenario, robot, grasp):
    start, end = hand_line(None, robot, grasp, (-1.0, 0.0, 0.0))
    target = grasp.copy()
    target[0] += 0.2

    def command(world, k):
        if k % 10 == 0:  # a planner that keeps asking for a short move, every 0.1 s
            world.command_trajectory(list(JOINT_NAMES), [(list(target), 0.5)])

    with World(scenario, params=WorldParams(command_timeout_s=0)) as w:
        w.set_state(grasp)
        w.set_hand("human", FAR)
        walk_through(w, start, end, 0.5, 150, command)
        assert w.counts["retreat"] >= 1 and w.deferred_commands > 0
        assert w.counts["contact"] == 0
        for _ in range(3):         # the hand is gone (and still): the next command is executed
            w.set_hand("human", FAR)
            w.step()
        w.command_trajectory(list(JOINT_NAMES), [(list(target), 0.5)])
        w.run_until_settled()
        assert np.allclose(w.joint_positions, target, atol=1e-6)


def per_capsule_clearance(robot, q, hand, hand_radius):
    from hrc_prm.geometry import segment_point_distance
    a, b, r = robot.link_capsules(q)
    return segment_point_distance(a, b, hand[None]) - r - hand_radius


def test_the_chosen_direction_separates_from_every_near_hand(scenario, robot, grasp):
    tcp = np.asarray(robot.fk_ee(grasp), float)
    rng = np.random.default_rng(3)
    r = Retreat(robot, robot.home)
    tried = 0
    for _ in range(20):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        hand = tcp + (scenario.hand_radius + 0.08) * u
        c0 = per_capsule_clearance(robot, grasp, hand, scenario.hand_radius)
        if c0.min() < 0.01:
            continue
        v, clear, _ = r.direction(grasp, hand[None], np.zeros((1, 3)), scenario.hand_radius)
        assert v is not None, "one hand alone can always be moved away from"
        tried += 1
        eps = 1e-4
        c1 = per_capsule_clearance(robot, grasp + eps * v, hand, scenario.hand_radius)
        near = c0 < r.params.distance + r.params.margin
        assert np.all((c1 - c0)[near] / eps >= -r.params.separating_tolerance - 1e-3)
        moves = np.linalg.norm(np.subtract(*robot.link_capsules(np.stack([grasp, grasp + 0.1]))[0]),
                               axis=-1) > 1e-9                   # not the base's capsules
        closest = int(np.argmin(np.where(moves, c0, np.inf)))
        assert c1[closest] > c0[closest], "the closest moving capsule separates"
        assert np.all(np.abs(v) <= robot.velocity_limits * (1 + 1e-9))
    assert tried >= 10


def test_a_fast_arm_is_not_turned_back_where_a_direction_it_nearly_moves_in_separates(
        scenario, robot, grasp):
    """The way back along the path wins at rest; with the arm running away from that path
    at 60 % of its limits, reversing first costs the time of a turn, and for some hands the
    gradient's direction (closer to the arm's motion) is chosen instead."""
    tcp = np.asarray(robot.fk_ee(grasp), float)
    back = grasp + np.array([0.3, -0.2, 0.1, 0.0, 0.0, 0.0])
    away = grasp - back
    away = 0.6 * away / np.max(np.abs(away) / robot.velocity_limits)
    rng = np.random.default_rng(5)
    choices = []
    for _ in range(40):
        u = rng.normal(size=3)
        hand = (tcp + (scenario.hand_radius + 0.08) * u / np.linalg.norm(u))[None]
        pair = []
        for velocity in (np.zeros(6), away):
            r = Retreat(robot, back)
            v, _, _ = r.direction(grasp, hand, np.zeros((1, 3)), scenario.hand_radius,
                                  velocity=velocity)
            pair.append(r.source if v is not None else None)
        choices.append(tuple(pair))
    assert ("path", "path") in choices and ("gradient", "gradient") in choices
    assert ("path", "gradient") in choices


def test_the_mean_velocity_of_a_turn_at_the_acceleration_limits(robot):
    r = Retreat(robot, robot.home)
    v = np.zeros(6)
    v[0] = r.a_max[0] * 0.2                   # reached after 0.2 s from rest
    assert np.allclose(r._mean_velocity(np.zeros(6), v, 0.6), v * (0.6 - 0.1) / 0.6)
    assert np.allclose(r._mean_velocity(np.zeros(6), v, 0.1), v * 0.25)   # half-way: a quarter
    assert np.allclose(r._mean_velocity(-v, v, 0.4), np.zeros(6))         # a reversal's mean


def test_no_separating_direction_among_hands_on_every_side(scenario, robot, grasp):
    """Hands all around the wrist: every motion approaches one of them, so no retreat."""
    a, b, _ = robot.link_capsules(grasp)
    hands = []
    for li in range(len(a)):
        mid = 0.5 * (a[li] + b[li])
        for u in np.vstack([np.eye(3), -np.eye(3)]):
            hands.append(mid + (robot.capsule_radii[li] + scenario.hand_radius + 0.05) * u)
    hands = np.array(hands)
    r = Retreat(robot, robot.home, RetreatParams())
    r.path.append(grasp - 0.2)       # a way back exists, but it too approaches a hand
    v, _, _ = r.direction(grasp, hands, np.zeros_like(hands), scenario.hand_radius)
    assert v is None


def test_the_path_is_recorded_at_its_spacing_and_kept_behind_the_arm(robot):
    r = Retreat(robot, robot.home, RetreatParams(spacing=0.045))
    q = robot.home.copy()
    for _ in range(100):
        q = q + np.array([0.01, 0, 0, 0, 0, 0])
        r.record(q)
    assert len(r.path) == 1 + 100 // 5
    steps = np.linalg.norm(np.diff(np.array(r.path), axis=0), axis=1)
    assert np.all(steps >= 0.045)
    r.start()
    r.record(q + 1.0)                 # no recording while retreating
    assert len(r.path) == 21
    r.stop(q + 0.001)
    assert np.allclose(r.path[-1], q + 0.001) and not r.active
    with pytest.raises(ValueError):
        RetreatParams(distance=math.nan).validated()


def test_a_fast_hand_triggers_the_retreat_farther_away(robot):
    """The arm needs time to get going: a hand closing at 2 m/s counts from its closing speed
    times lead_time (1.2 m), a 0.5 m/s one from 0.3 m (more than `distance`, 0.25 m)."""
    r = Retreat(robot, robot.home)
    clear = np.array([[0.5]])
    assert r.wanted(clear, np.array([[2.0]])) and not r.can_end(clear, np.array([[2.0]]))
    assert not r.wanted(clear, np.array([[0.5]])) and r.can_end(clear, np.array([[0.5]]))
    assert r.wanted(np.array([[0.2]]), np.array([[0.5]]))
    assert not r.wanted(np.array([[0.2]]), np.array([[-0.5]])), "a hand moving away"
    assert r.wanted(np.array([[0.05]]), np.array([[0.0]])), "within keep_out, closing or not"
