"""Speed and separation monitoring and the dead-man watchdog in the world core (no DDS).

The evasive retreat is off here (NO_RETREAT): these tests are about the monitor alone; the
retreat has its own, test_sim_retreat.py."""
import math

import numpy as np
import pytest

from hrc_prm.robot import JOINT_NAMES
from hrc_sim.retreat import RetreatParams
from hrc_sim.safety import SafetyMonitor, SafetyParams, admissible_scale
from hrc_sim.world import (CONTACT, PROTECTIVE_STOP, RESUME, SPEED_REDUCTION, WATCHDOG, World,
                           WorldParams)

OFF = SafetyParams(enabled=False)
NO_RETREAT = RetreatParams(enabled=False)
FAR = np.array([2.5, 2.5, 1.5])


def kinds(world):
    return [ev.kind for ev in world.events]


def sweep(world, robot, hand_path, pan_to=1.9, steps=400, leave_at=None):
    """From pan -1.9, pan at full speed toward a hand that moves along hand_path(t)."""
    start = world.home.copy()
    start[0] = -1.9
    world.set_state(start)
    world.set_hand("human", FAR)
    target = start.copy()
    target[0] = pan_to
    t0 = world.elapsed
    world.command_trajectory(list(JOINT_NAMES), [(list(target), (pan_to + 1.9) / math.pi)])
    vs, scales = [world.joint_velocities], []
    for k in range(steps):
        t = world.elapsed - t0
        world.set_hand("human", FAR if leave_at is not None and t >= leave_at else hand_path(t))
        world.step()
        vs.append(world.joint_velocities)
        scales.append(world._tracker.scale)
    return target, np.array(vs), np.array(scales)


def approach(robot, at=0.0, speed=2.0, length=2.4):
    """A hand that runs at `speed` over `length` m to the TCP's position at pan 1.3 and stays."""
    q = robot.home.copy()
    q[0] = 1.3
    goal = robot.fk_ee(q)
    start = goal + length * np.array([0.8, 0.0, 0.6])

    def path(t):
        s = min(max(t - at, 0.0) * speed / length, 1.0)
        return start + s * (goal - start)
    return path


def hand_at_clearance(world, clearance, direction=(1.0, 0.0, 0.0)):
    """A hand point on a ray from the TCP at the given arm-hand clearance (bisection)."""
    from hrc_sim.world import _per_sphere_distance
    tcp, u = world.tcp_position(), np.asarray(direction, float) / np.linalg.norm(direction)
    lo, hi = 0.0, 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        d = _per_sphere_distance(world.robot, world.joint_positions, (tcp + mid * u)[None],
                                 world.hand_radius)[0]
        lo, hi = (mid, hi) if d < clearance else (lo, mid)
    return tcp + hi * u


def test_protective_separation_formula_at_rest_and_at_speed(robot):
    p = SafetyParams()
    m = SafetyMonitor(robot, 0.05, p)
    hand = np.array([[0.9, 0.0, 1.0]])
    # arm standing: S_p = K T_r + C + Z_d + Z_r
    sp0, d = m.protective_distance(robot.home, np.zeros(6), hand)
    assert np.allclose(sp0, p.human_speed * p.reaction_time + p.intrusion + p.human_uncertainty
                       + p.robot_uncertainty)
    assert sp0.min() == pytest.approx(0.23)
    # full pan speed: S_h includes T_s = pi / 2 pi = 0.5 s, so S_p >= K (T_r + T_s) = 1.2 m
    vn = np.array([math.pi, 0, 0, 0, 0, 0])
    sp1, d1 = m.protective_distance(robot.home, vn, hand)
    assert np.allclose(d1, d)
    assert sp1.min() >= p.human_speed * (p.reaction_time + 0.5) + 0.03 - 1e-9
    half, _ = m.protective_distance(robot.home, vn, hand, scale=0.5)
    assert np.all(sp0 < half) and np.all(half < sp1)
    # the admissible scale is the root of S_p(sigma) = d
    c, b, a, dd = m.terms(robot.home, vn, hand)
    s = admissible_scale(dd, c, b, a)
    inside = (s > 0) & (s < 1)
    assert inside.any()
    assert np.allclose((c + b * s + a * s * s)[inside], dd[inside])
    assert admissible_scale(0.1, 0.23, 1.0, 0.5) == 0.0
    assert admissible_scale(5.0, 0.23, 1.0, 0.5) == 1.0
    # a measured hand faster than K and a stale hand sample both widen S_p
    fast, _ = m.protective_distance(robot.home, vn, hand, hand_velocities=[[3.0, 0, 0]])
    stale, _ = SafetyMonitor(robot, 0.05, SafetyParams(stale_hand_after=0.1)).protective_distance(
        robot.home, vn, hand, hand_ages=[0.6])
    same, _ = m.protective_distance(robot.home, vn, hand, hand_ages=[0.6])  # off by default
    assert np.array_equal(same, sp1)
    assert np.all(fast > sp1) and np.all(stale > sp1 + 0.99 * p.human_speed * 0.5)


def test_the_metric_clearance_is_hrc_prms_arm_hand_distance(scenario, robot):
    """The monitor shares its forward kinematics with the separation metric: same numbers."""
    from hrc_sim.world import _per_sphere_distance
    rng = np.random.default_rng(0)
    with World(scenario, params=WorldParams(retreat=NO_RETREAT, command_timeout_s=0)) as w:
        for _ in range(20):
            q = rng.uniform(robot.joint_lower, robot.joint_upper)
            w._tracker.q[:] = q
            w._tracker.v[:] = 0.3
            w._tracker.active = True
            hand = rng.uniform([0.2, -0.5, 0.75], [1.0, 0.5, 1.3])
            w.set_hand("human", hand)
            w._check_hands(q, True)
            assert w.separation == _per_sphere_distance(robot, q, hand[None], w.hand_radius)[0]


def test_full_speed_toward_an_approaching_hand_slows_and_stops_before_contact(scenario, robot):
    path = approach(robot)
    with World(scenario, params=WorldParams(retreat=NO_RETREAT, safety=OFF, command_timeout_s=0)) as w:
        sweep(w, robot, path)
        assert CONTACT in kinds(w), "without the layer this sweep hits the hand"
    with World(scenario, params=WorldParams(retreat=NO_RETREAT, command_timeout_s=0)) as w:
        target, vs, scales = sweep(w, robot, path)
        ks = kinds(w)
        assert CONTACT not in ks and w.min_separation > 0.0
        assert ks.index(SPEED_REDUCTION) < ks.index(PROTECTIVE_STOP)
        assert scales.min() == 0.0 and not w.moving
        assert abs(vs[:, 0]).max() > 0.8 * math.pi, "it was fast when the hand came"
        acc = np.abs(np.diff(vs, axis=0)) / w.dt
        assert np.all(acc <= w.acceleration_limits * (1 + 1e-9)), "stops within the limits"
        assert w.counts["separation_violation"] == 0
        stop = next(e for e in w.events if e.kind == PROTECTIVE_STOP)
        assert stop.agent_a == "arm" and stop.agent_b == "human" and stop.distance > 0.2


def test_it_resumes_when_the_hand_leaves_and_reaches_the_target(scenario, robot):
    with World(scenario, params=WorldParams(retreat=NO_RETREAT, command_timeout_s=0)) as w:
        target, vs, scales = sweep(w, robot, approach(robot), steps=500, leave_at=2.0)
        w.run_until_settled()
        ks = kinds(w)
        assert PROTECTIVE_STOP in ks and ks[-1] == RESUME
        assert np.allclose(w.joint_positions, target, atol=1e-6)
        assert w.counts["contact"] == 0
        assert scales[-1] == 1.0


def test_a_slowed_motion_keeps_the_commanded_path(scenario, robot):
    """Time scaling: on a multi-joint straight joint-space segment (joints at different
    speeds) the slow-down to a stop keeps the arm on the segment."""
    q0 = robot.home.copy()
    q1 = q0 + np.array([1.2, 0.3, -0.3, 0.5, 0.25, -0.8])
    u = (q1 - q0) / np.linalg.norm(q1 - q0)
    with World(scenario, params=WorldParams(retreat=NO_RETREAT, command_timeout_s=0)) as w:
        w.set_hand("human", FAR)
        w.command_trajectory(list(JOINT_NAMES), [(list(q1), 2.0)])
        for _ in range(60):  # past the start-up ramp: the tracker is on its reference
            w.set_hand("human", FAR)
            w.step()
        hand = hand_at_clearance(w, 0.27, (1.0, -1.0, 0.0))
        off, scales = [], []
        for _ in range(150):
            w.set_hand("human", hand)
            w.step()
            rel = w.joint_positions - q0
            off.append(np.linalg.norm(rel - (rel @ u) * u))
            scales.append(w._tracker.scale)
        assert min(scales) < 0.5, "the hand slowed the motion"
        assert max(off) < 1e-9
        assert w.counts["contact"] == 0


def test_hysteresis_a_stopped_arm_resumes_only_with_margin(scenario, robot):
    p = SafetyParams()
    stop_at = p.human_speed * p.reaction_time + p.human_uncertainty + p.robot_uncertainty
    with World(scenario, params=WorldParams(retreat=NO_RETREAT, command_timeout_s=0)) as w:
        near = hand_at_clearance(w, stop_at - 0.03)
        within = hand_at_clearance(w, stop_at + 0.5 * p.hysteresis)
        clear = hand_at_clearance(w, stop_at + 1.5 * p.hysteresis)
        target = w.home + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.5])  # wrist_3 only

        def hold_hand(point, n):
            for _ in range(n):
                w.set_hand("human", point)
                w.step()

        hold_hand(near, 3)
        w.command_trajectory(list(JOINT_NAMES), [(list(target), 2.0)])
        hold_hand(near, 5)
        assert w.separation < stop_at and w.safety.state == "stopped" and not w.moving
        hold_hand(within, 10)  # clear of S_p, but within the hysteresis: still stopped
        assert stop_at < w.separation < stop_at + p.hysteresis
        assert w.safety.state == "stopped" and not w.moving
        hold_hand(clear, 10)
        assert w.safety.state != "stopped" and w.moving
        assert kinds(w) == [PROTECTIVE_STOP, RESUME]


def test_a_hand_near_a_standing_arm_is_no_intervention(scenario):
    with World(scenario, params=WorldParams(retreat=NO_RETREAT)) as w:
        hand = hand_at_clearance(w, 0.1)
        for _ in range(30):
            w.set_hand("human", hand)
            w.step()
        assert w.separation == pytest.approx(0.1, abs=1e-6)
        assert w.events == []


def stream_until(world, t_end, pan_to=1.9):
    """The planner's protocol: every 0.1 s the whole path (here one way point at rest at
    pan_to, timed at the limits) from the arm's state."""
    while world.elapsed < t_end - 1e-9:
        p = world.joint_positions
        p[0] = pan_to
        world.command_trajectory(list(JOINT_NAMES), [(list(p), 0.01, [0.0] * 6)])
        for _ in range(10):
            world.set_hand("human", FAR)
            world.step()


def full_speed(world):
    """From pan -1.9, commands toward pan 1.9 at full speed re-sent every 0.1 s for 0.8 s."""
    start = world.home.copy()
    start[0] = -1.9
    world.set_state(start)
    t_end = world.elapsed + 0.8
    while world.elapsed < t_end - 1e-9:
        target = world.joint_positions
        target[0] = 1.9
        world.command_trajectory(list(JOINT_NAMES),
                                 [(list(target), (1.9 - world.joint_positions[0]) / math.pi)])
        for _ in range(10):
            world.set_hand("human", FAR)
            world.step()
    assert abs(world.joint_velocities[0]) == pytest.approx(math.pi)


def test_dead_man_stops_the_arm_when_commands_stop(scenario):
    timeout = 0.2
    with World(scenario, params=WorldParams(retreat=NO_RETREAT, command_timeout_s=timeout)) as w:
        full_speed(w)
        # a long trajectory at full speed, then silence (a sender killed mid-motion)
        target = w.joint_positions
        target[0] = 1.9
        w.command_trajectory(list(JOINT_NAMES), [(list(target), 1.9 / math.pi)])
        t_cmd = w.elapsed
        vs, ts = [], []
        while w.elapsed < t_cmd + 1.5:
            w.set_hand("human", FAR)
            w.step()
            vs.append(w.joint_velocities)
            ts.append(w.elapsed)
        vs, ts = np.array(vs), np.array(ts)
        dog = [e for e in w.events if e.kind == WATCHDOG]
        assert len(dog) == 1 and dog[0].time - t_cmd == pytest.approx(timeout, abs=w.dt + 1e-9)
        acc = np.abs(np.diff(vs, axis=0)) / w.dt
        assert np.all(acc <= w.acceleration_limits * (1 + 1e-9))
        fired = dog[0].time
        speed_at = np.abs(vs[ts <= fired + 1e-9][-1, 0])
        assert speed_at >= math.pi - w.acceleration_limits[0] * w.dt, "at full speed when it fired"
        rest = ts[np.argmax(np.all(np.abs(vs) < 1e-9, axis=1))]
        # at rest within the timeout plus the stopping time at full speed (+ two steps)
        assert rest - t_cmd <= timeout + math.pi / w.acceleration_limits[0] + 2 * w.dt
        assert abs(w.joint_positions[0] - target[0]) > 0.3, "stopped short of the old target"
        # commands come back: RESUME, and the arm moves again
        w.command_trajectory(list(JOINT_NAMES), [(list(target), 1.0)])
        for _ in range(10):
            w.step()
        assert kinds(w)[-1] == RESUME and w.moving
        for _ in range(10):  # and silence again: the dead-man fires again at its timeout
            w.step()
        assert kinds(w)[-1] == WATCHDOG


def test_a_killed_planner_stream_stops_the_arm(scenario):
    """The planner's protocol (the whole path every 0.1 s), then silence."""
    with World(scenario, params=WorldParams(retreat=NO_RETREAT, command_timeout_s=0.2)) as w:
        start = w.home.copy()
        start[0] = -1.9
        w.set_state(start)
        stream_until(w, w.elapsed + 1.0)
        t_last = w.elapsed - 0.1  # stream_until's last command
        v = abs(w.joint_velocities[0])
        assert v > 0.9 * math.pi
        while w.moving:
            w.step()
        # the dead-man fires 0.2 s after the last command; the arm brakes from v at the
        # limit, plus the jerk ramp a / j
        ramp = w.acceleration_limits[0] / w.jerk_limits[0]
        assert w.elapsed - t_last <= 0.2 + v / w.acceleration_limits[0] + ramp + 2 * w.dt


def test_protective_separation_counts_the_jerk_limited_stop(robot):
    """T_s is the tracker's own stop: a world stop from a cruise at sigma times the commanded
    speed is at rest after sigma T_s1 + a / j (hrc_sim.trajectory); below the jerk ramp's
    speed it is 2 sqrt(sigma T_s1 T_j). S_p grows with sigma, and the admissible scale is
    where it meets the clearance."""
    from hrc_sim.trajectory import Tracker, Trajectory
    m = SafetyMonitor(robot, 0.05, SafetyParams())
    vn = np.array([math.pi, 0, 0, 0, 0, 0])
    hand = np.array([[0.9, 0.0, 1.0]])
    terms = m.separation_terms(*m.geometry(robot.home, vn), vn, hand)
    a, j = robot.acceleration_limits[0], robot.jerk_limits[0]
    assert terms.T_j == pytest.approx(a / j)
    for sigma in (0.2, 0.6, 1.0):
        q0 = robot.home.copy()
        q0[0] = -1.9
        tr = Tracker(q0, robot.velocity_limits, robot.acceleration_limits, robot.jerk_limits, 1e-3)
        tr.start(Trajectory(np.array([0.01]), (q0 + np.array([3.8, 0, 0, 0, 0, 0]))[None, :]))
        tr.scale = sigma
        while np.any(np.abs(tr.a) > 1e-9) or abs(tr.v[0]) < 1e-3:
            tr.step()
        tr.hold()
        t = 0.0
        while tr.moving:
            tr.step()
            t += tr.dt
        assert float(terms.stop_time(sigma)) == pytest.approx(t, abs=2e-3)
    tiny = 0.5 * terms.T_j / terms.T_s1              # below the ramp's speed
    assert float(terms.stop_time(tiny)) == pytest.approx(2 * math.sqrt(tiny * terms.T_s1 * terms.T_j))
    sigmas = np.linspace(0, 1, 101)
    sp = np.array([terms.at(s).min() for s in sigmas])
    assert np.all(np.diff(sp) > 0)
    p = SafetyParams()
    assert sp[0] == pytest.approx(p.human_speed * p.reaction_time + p.human_uncertainty
                                  + p.robot_uncertainty)
    d = np.full_like(terms.d, 0.5 * (sp[0] + sp[-1]))
    s = terms.admissible(d)
    assert np.all((s > 0) & (s < 1)) and np.allclose(terms.at(s), d, atol=1e-6)
