"""The world core without DDS: trajectories within limits, grasps, safety events, bad input."""
import math

import numpy as np
import pytest

from hrc_prm.robot import JOINT_NAMES, RobotModel
from hrc_prm.scenario import can_grasp_point, load_scenario
from hrc_sim.world_episode import run_world_episode
from hrc_sim.human import HumanParams
from hrc_sim.retreat import RetreatParams
from hrc_sim.trajectory import TrajectoryError
from hrc_sim.safety import SafetyParams
from hrc_sim.world import CONTACT, REJECTED_INPUT, SEPARATION_VIOLATION, World, WorldParams

FAST = HumanParams(speed=1.5, noise=0.01, linger=0.2, drop_pause=0.05)


@pytest.fixture
def world(scenario):
    # scripted single trajectories (no command stream): the dead-man is off here; the
    # safety functions have their own tests (test_sim_safety.py)
    w = World(scenario, params=WorldParams(command_timeout_s=0.0))
    yield w
    w.close()


def park_hand(world):
    """Keep the hand far from the arm so only the commanded motion matters."""
    world.set_hand("human", (2.5, 2.5, 1.5))


def move(world, q, duration=2.0, max_time=10.0):
    world.command_trajectory(list(JOINT_NAMES), [(list(q), duration)])
    qs, vs = [world.joint_positions], [world.joint_velocities]
    t_end = world.elapsed + max_time
    while world.trajectory_active and world.elapsed < t_end:
        world.step()
        qs.append(world.joint_positions)
        vs.append(world.joint_velocities)
    world.step()  # the step after arrival reports zero speed
    return np.array(qs), np.array(vs)


def test_trajectory_reaches_target_within_speed_and_acceleration_limits(world):
    park_hand(world)
    target = world.home + np.array([0.8, 0.3, -0.4, 0.5, -0.6, 1.0])
    qs, vs = move(world, target, duration=0.3)  # asks for more than the limits allow
    assert np.allclose(qs[-1], target, atol=1e-6)
    assert np.all(np.abs(vs) <= world.velocity_limits + 1e-9)
    acc = np.abs(np.diff(vs, axis=0)) / world.dt
    assert np.all(acc <= world.acceleration_limits * (1 + 1e-6))
    # the limits bind: 1.0 rad at 2 pi rad/s^2 takes at least 2 sqrt(1 / 2 pi) = 0.80 s
    assert world.elapsed >= 2 * math.sqrt(1.0 / world.acceleration_limits[5]) - 1e-9
    assert not world.moving


def test_time_from_start_is_honoured_when_within_limits(world):
    park_hand(world)
    target = world.home + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    world.command_trajectory(list(JOINT_NAMES), [(list(target), 2.0)])
    for _ in range(100):  # 1 s: half way along a linear reference
        world.step()
    assert world.joint_positions[0] - world.home[0] == pytest.approx(0.15, abs=0.02)


def test_joint_names_are_matched_by_name(world):
    park_hand(world)
    names = list(reversed(JOINT_NAMES))
    target = world.home.copy()
    target[0] += 0.2
    world.command_trajectory(names, [(list(reversed(target.tolist())), 1.0)])
    world.run_until_settled()
    assert np.allclose(world.joint_positions, target, atol=1e-6)


def rest_to_rest(world, distance):
    """The time-optimal jerk-limited time of joint 0 moving `distance` from rest to rest."""
    v, a, j = world.velocity_limits[0], world.acceleration_limits[0], world.jerk_limits[0]
    trapezoid = distance / v + v / a if distance >= v * v / a else 2 * math.sqrt(distance / a)
    return trapezoid + a / j


@pytest.mark.parametrize("distance", [0.4, 1.5, 3.0])
def test_whole_path_resent_every_step_is_as_fast_as_one_command(world, distance):
    """The planner's protocol: every 0.1 s the path from where the arm is; a new command
    joins the running motion from the arm's state, so the re-sends cost nothing."""
    park_hand(world)
    start = world.home.copy()
    start[0] = -1.6
    world.set_state(start)
    end = start.copy()
    end[0] += distance
    speeds = []
    while world.elapsed < 5.0 and (world.trajectory_active or world.elapsed < 0.05):
        if round(world.elapsed / world.dt) % 10 == 0:
            world.command_trajectory(list(JOINT_NAMES), [(list(end), 0.01, [0.0] * 6)])
        world.step()
        speeds.append(abs(world.joint_velocities[0]))
    bound = rest_to_rest(world, distance)
    assert bound - 1e-9 <= world.elapsed <= bound + 2 * world.dt
    assert np.allclose(world.joint_positions, end, atol=1e-9)
    assert max(speeds) <= world.velocity_limits[0] + 1e-9
    peak = int(np.argmax(speeds))   # speed rises to its peak, then falls: no stop in between
    assert np.all(np.diff(speeds[:peak + 1]) >= -1e-9) and np.all(np.diff(speeds[peak:]) <= 1e-9)


def test_the_arm_stays_on_the_commanded_straight_segments(world):
    """Random two-segment paths, re-sent every 0.1 s from where the arm is (as the planner
    does), and every other one turned back mid-segment: the executed path never leaves the
    straight segments between the way points, and the limits hold."""
    park_hand(world)
    rng = np.random.default_rng(3)
    worst, vs = 0.0, [world.joint_velocities]
    names = list(JOINT_NAMES)
    for trial in range(6):
        a = world.joint_positions
        b = np.clip(a + rng.uniform(-0.6, 0.6, 6), world.lower + 0.1, world.upper - 0.1)
        c = np.clip(b + rng.uniform(-0.6, 0.6, 6), world.lower + 0.1, world.upper - 0.1)
        rest = [0.0] * 6
        world.command_trajectory(names, [(list(b), 0.01, rest), (list(c), 0.02, rest)])
        passed_b, turned, end = False, False, c
        for k in range(1, 500):
            q = world.joint_positions
            passed_b = passed_b or np.allclose(q, b, atol=1e-12)
            if k % 10 == 0 and world.trajectory_active:
                if trial % 2 and k == 20 and not passed_b:
                    turned, end = True, a   # back to a along the same segment
                    world.command_trajectory(names, [(list(a), 0.01, rest)])
                elif not turned:
                    world.command_trajectory(names, ([] if passed_b else [(list(b), 0.01, rest)])
                                             + [(list(c), 0.02, rest)])
            world.step()
            vs.append(world.joint_velocities)
            worst = max(worst, min(_segment_distance(world.joint_positions, a, b),
                                   _segment_distance(world.joint_positions, b, c)))
            if not world.trajectory_active:
                break
        assert np.allclose(world.joint_positions, end, atol=1e-9)
        assert turned == bool(trial % 2)
    assert worst < 1e-9, f"left the straight segments by {worst:.2e} rad"
    vs = np.array(vs)
    assert np.all(np.abs(vs) <= world.velocity_limits + 1e-9)
    assert np.all(np.abs(np.diff(vs, axis=0)) / world.dt <= world.acceleration_limits * (1 + 1e-6))


def _segment_distance(q, p0, p1):
    d = p1 - p0
    n = float(d @ d)
    t = 0.0 if n < 1e-18 else float(np.clip((q - p0) @ d / n, 0.0, 1.0))
    return float(np.linalg.norm(p0 + t * d - q))


def test_an_empty_trajectory_stops_the_arm_at_once(world):
    park_hand(world)
    target = world.home + np.array([1.5, 0, 0, 0, 0, 0])
    world.command_trajectory(list(JOINT_NAMES), [(list(target), 0.01)])
    for _ in range(40):
        world.step()
    v0 = abs(world.joint_velocities[0])
    assert v0 > 2.0
    assert world.command_trajectory(list(JOINT_NAMES), []) is None
    steps = 0
    while world.moving:
        world.step()
        steps += 1
    a, j = world.acceleration_limits[0], world.jerk_limits[0]
    assert steps * world.dt <= v0 / a + a / j + 2 * world.dt
    assert world.joint_positions[0] < target[0] - 0.3 and not world.rejected


def test_a_stamped_trajectory_starts_at_its_stamp(world):
    park_hand(world)
    target = world.home + np.array([0.3, 0, 0, 0, 0, 0])
    world.command_trajectory(list(JOINT_NAMES), [(list(target), 0.01)], start_in=0.05)
    for _ in range(4):
        world.step()
        assert not world.moving
    world.step()
    assert world.moving


def test_velocities_beyond_the_limits_are_refused(world):
    park_hand(world)
    fast = [4.0] + [0.0] * 5
    with pytest.raises(TrajectoryError, match="velocities"):
        world.command_trajectory(list(JOINT_NAMES), [(list(world.home), 1.0, fast)])
    assert world.rejected == {"trajectory.points[0].velocities": 1}


def bad_trajectories(world):
    ok = list(world.home)
    names = list(JOINT_NAMES)
    beyond = list(world.home)
    beyond[2] = world.upper[2] + 0.5
    return {
        "unknown joint": (names[:5] + ["gripper_joint"], [(ok, 1.0)]),
        "missing joint": (names[:5], [(ok[:5], 1.0)]),
        "NaN": (names, [([math.nan] + ok[1:], 1.0)]),
        "inf": (names, [(ok[:5] + [math.inf], 1.0)]),
        "outside limits": (names, [(beyond, 1.0)]),
        "wrong count": (names, [(ok + [0.0], 1.0)]),
        "times not increasing": (names, [(ok, 1.0), (ok, 0.5)]),
    }


def test_each_bad_trajectory_is_rejected_counted_and_the_arm_holds_still(world):
    park_hand(world)
    # start a motion first: a rejected command must stop it, not let it run on
    target = world.home + np.array([0.5, 0, 0, 0, 0, 0])
    world.command_trajectory(list(JOINT_NAMES), [(list(target), 1.0)])
    for _ in range(30):
        world.step()
    cases = bad_trajectories(world)
    for label, (names, points) in cases.items():
        with pytest.raises(TrajectoryError):
            world.command_trajectory(names, points)
    assert sum(world.rejected.values()) == len(cases)
    assert world.counts["rejected_input"] == len(cases)
    assert all(ev.kind == REJECTED_INPUT for ev in world.events)
    for _ in range(100):  # braking within the limits, then still
        world.step()
    q_stop = world.joint_positions
    assert not world.moving
    assert abs(q_stop[0] - target[0]) > 0.05, "the rejected command must have stopped the motion"
    for _ in range(50):
        world.step()
    assert np.array_equal(world.joint_positions, q_stop)


def test_bad_hand_input_is_dropped_and_counted(world):
    world.set_hand("human", (1.2, 0.1, 0.9))
    for bad in [(math.nan, 0, 1), (0, math.inf, 1), (1, 2)]:
        with pytest.raises(ValueError):
            world.set_hand("human", bad)
    with pytest.raises(ValueError):
        world.set_hand("nobody", (1, 1, 1))
    assert np.allclose(world.hands["human"], (1.2, 0.1, 0.9))
    assert sum(world.rejected.values()) == 4
    world.step()


def test_robot_grasp_credits_the_robot_and_removes_the_can(scenario, world):
    park_hand(world)
    robot = RobotModel.for_scenario(scenario)
    can = scenario.can("can_1")
    q = robot.ik_grasp(can, scenario=scenario)
    move(world, q, duration=2.0)
    assert ("can_1", "robot") in world.taken
    assert "can_1" not in world.remaining
    assert np.linalg.norm(world.tcp_position() - can_grasp_point(can)) <= scenario.distances.d_g
    assert world.counts["contact"] == 0
    assert world.cans_by_agent()["robot"] == 1


def test_motion_into_the_hand_is_a_separation_violation_then_a_contact(scenario):
    # the metrics without the safety layer (with it, this motion stops before the hand)
    world = World(scenario, params=WorldParams(command_timeout_s=0.0,
                                               safety=SafetyParams(enabled=False)))
    q_goal = world.home + np.array([0.0, 0.6, -0.6, 0.0, 0.0, 0.0])
    # put the hand on the TCP's path: where the TCP will be at the end of the motion
    world.set_hand("human", RobotModel.for_scenario(world.scenario).fk_ee(q_goal))
    move(world, q_goal, duration=1.0)
    kinds = [ev.kind for ev in world.events]
    assert SEPARATION_VIOLATION in kinds and CONTACT in kinds
    assert kinds.index(SEPARATION_VIOLATION) < kinds.index(CONTACT)
    assert world.min_separation <= 0.0
    assert world.counts["separation_violation"] == 1, "one event per violation, not per step"


def test_a_hand_takes_a_can_only_when_it_rests_there(scenario, world):
    g = can_grasp_point(scenario.can("can_4"))
    # sweep straight over the can at 0.5 m/s, passing 1 cm above its grasp point
    for x in np.arange(g[0] + 0.3, g[0] - 0.3, -0.005):
        world.set_hand("human", (x, g[1], g[2] + 0.01))
        world.step()
    assert "can_4" in world.remaining
    for _ in range(int(round(0.1 / world.dt))):  # 0.09 s between the first and last sample
        world.set_hand("human", g + [0.0, 0.0, 0.01])
        world.step()
    assert "can_4" in world.remaining, "not before the dwell time"
    world.step()
    assert ("can_4", "human") in world.taken


def test_standing_arm_near_a_hand_is_not_a_violation(scenario):
    # the metric's definition, so without the retreat (which would move the arm away)
    with World(scenario, params=WorldParams(command_timeout_s=0.0,
                                            retreat=RetreatParams(enabled=False))) as world:
        tcp = world.tcp_position()
        world.set_hand("human", tcp + np.array([0.0, 0.0, 0.15]))
        for _ in range(20):
            world.step()
        assert world.separation < world.d_hum
        assert world.counts["separation_violation"] == 0


def test_arm_into_the_table_is_a_contact_event(world):
    park_hand(world)
    q = world.home.copy()
    q[1], q[2] = -0.5, 1.5  # shoulder lowered: the TCP ends 0.18 m below the table top
    move(world, q, duration=1.5)
    names = {(ev.agent_a, ev.agent_b) for ev in world.events if ev.kind == CONTACT}
    assert any(b == "table" for _, b in names), names


def test_arm_into_a_can_it_is_not_grasping_is_a_contact_event(scenario, world):
    park_hand(world)
    # found by search: the wrist sweeps through can_2 while the TCP is > 0.1 m from its top
    q = np.array([0.17, -1.204, 2.059, -1.298, -1.076, 0.817])
    assert np.linalg.norm(RobotModel.for_scenario(scenario).fk_ee(q)
                          - can_grasp_point(scenario.can("can_2"))) > 0.1
    move(world, q, duration=2.0)
    hits = [ev for ev in world.events if ev.kind == CONTACT]
    assert hits and {ev.agent_b for ev in hits} == {"can_2"}
    assert all(ev.agent_a.startswith("arm:") for ev in hits)
    n = len(hits)
    for _ in range(20):  # resting in contact: no new events
        world.step()
    assert len([ev for ev in world.events if ev.kind == CONTACT]) == n
    assert "can_2" in world.remaining


def test_human_alone_clears_the_default_table_and_same_seed_same_episode(scenario):
    a = run_world_episode(scenario, seed=5, human_params=FAST, trace_rate_hz=10)
    b = run_world_episode(scenario, seed=5, human_params=FAST, trace_rate_hz=10)
    c = run_world_episode(scenario, seed=6, human_params=FAST, trace_rate_hz=10)
    assert a.summary["done"] and a.summary["cans_by_agent"] == {"robot": 0, "human": 6}
    assert a.summary == b.summary and a.trace == b.trace
    assert [t["id"] for t in a.summary["taken"]] != [t["id"] for t in c.summary["taken"]] \
        or a.trace != c.trace
    assert a.summary["safety_events"]["contacts"] == 0


def test_the_order_of_cans_depends_on_the_seed_not_on_dt_or_noise(scenario):
    def order(dt, noise):
        ep = run_world_episode(scenario, seed=4, world_params=WorldParams(dt=dt),
                         human_params=HumanParams(speed=1.5, noise=noise, linger=0.2))
        return [t["id"] for t in ep.summary["taken"]], ep.summary["completion_time_s"]
    base, t_base = order(0.01, 0.01)
    for dt, noise in ((0.05, 0.01), (0.01, 0.0), (0.1, 0.03)):
        o, t = order(dt, noise)
        assert o == base
        assert t == pytest.approx(t_base, abs=1.0)


def test_two_humans_share_the_table():
    s = load_scenario("two_humans")
    ep = run_world_episode(s, seed=1, human_params=FAST)
    assert ep.summary["done"]
    by = ep.summary["cans_by_agent"]
    assert sum(by.values()) == len(s.cans) and by["robot"] == 0
    assert all(by[h.id] > 0 for h in s.humans), by


def test_render_gives_a_picture_of_the_scene(world):
    img = world.render(160, 120)
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 20  # not a blank frame


def test_hand_velocity_from_stamps_is_not_fooled_by_bunched_arrivals(scenario):
    """Over DDS two hand points can arrive in one world step: between stamps the hand's
    velocity is its own (0.5 m/s); between arrival steps it reads 1 cm in one 10 ms step."""
    start = np.array([1.2, 0.15, 0.9])
    for stamped, expect in ((True, 0.5), (False, 1.0)):
        with World(scenario, params=WorldParams(command_timeout_s=0.0)) as w:
            w.set_hand("human", start, stamp=10.00 if stamped else None)
            w.step()
            w.set_hand("human", start + [0.01, 0, 0], stamp=10.02 if stamped else None)
            w.set_hand("human", start + [0.02, 0, 0], stamp=10.04 if stamped else None)
            w.step()
            assert np.linalg.norm(w.hand_velocities["human"]) == pytest.approx(expect), stamped


def test_the_tracker_plans_an_input_on_which_ruckig_raises():
    """A rest-to-rest line recorded from a stack run, whose distance is the boundary between
    two profile shapes (2 a^3 / j^2): Ruckig 0.19 raises on it, and the world's node died of
    that. The tracker solves it again off the boundary, within the limits."""
    import ruckig
    from hrc_sim.trajectory import Tracker

    def recorded():
        inp = ruckig.InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
        inp.target_position = [0.002809925892415992]
        inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
        inp.max_velocity, inp.max_acceleration = [7.02481473103998], [14.04962946207996]
        inp.max_jerk = [1404.962946207996]
        return inp

    with pytest.raises(ruckig.RuckigError):
        ruckig.Ruckig(1).calculate(recorded(), ruckig.Trajectory(1))
    robot = RobotModel()
    tr = Tracker(robot.home.copy(), robot.velocity_limits, robot.acceleration_limits,
                 robot.jerk_limits, 1e-3)
    traj = ruckig.Trajectory(1)
    tr._solve(1, recorded(), traj)
    assert tr.boundary_retries == 1
    assert traj.at_time(traj.duration)[0][0] == pytest.approx(0.002809925892415992, abs=1e-12)
    assert 0.03 < traj.duration < 0.05
