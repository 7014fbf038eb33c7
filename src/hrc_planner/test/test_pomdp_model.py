"""The HRC POMDP on a small hand-made roadmap: motion limits, grasps, rewards, the shield
and bounds. Models are built with the shipped decision rules unless a test names others."""
import numpy as np
import pytest

from hrc_planner.pomdp.decision_rules import DecisionRules
from hrc_planner.pomdp import kernels
from hrc_planner.pomdp.hrc_model import (HrcModel, HumanMotion, ModelParams, Phase, RoadmapArrays,
                                          Rewards)
from hrc_planner.pomdp import rng as prng


def line_roadmap(n=11, spacing=0.2, goals=(4, 10), vmax=np.pi, xs=None, amax=None):
    """Nodes on a line along joint 0 (and the end effector along x, 1 m per rad); `xs`
    places them (long edges), `amax` gives acceleration limits."""
    xs = np.arange(n) * spacing if xs is None else np.asarray(xs, float)
    n = len(xs)
    q = np.zeros((n, 6))
    q[:, 0] = xs
    ee = np.stack([q[:, 0], np.zeros(n), np.full(n, 0.9)], axis=1)
    goals = np.array(goals)
    dist = np.abs(q[None, :, 0] - q[goals][:, None, 0])
    idx = np.arange(n)
    next_hop = np.where(idx[None, :] < goals[:, None], idx + 1, idx - 1)
    next_hop[np.arange(len(goals)), goals] = -1
    cap_a = np.stack([ee, ee], axis=1)
    cap_b = cap_a + np.array([0.0, 0.0, 0.1])
    return RoadmapArrays(q, ee, dist, next_hop, goals, ee[goals] + [0, 0, -0.0],
                         np.full(6, vmax), cap_a, cap_b, np.array([0.05, 0.05]),
                         np.full(n, 0.5), acceleration_limits=None if amax is None
                         else np.full(6, amax))


def model(humans=((5.0, 5.0, 0.9),), dropoffs=((5.0, 6.0, 0.9),), rules=DecisionRules(), **kw):
    """The line model; its hands ignore the arm unless `human` says otherwise (the tests of
    the arm's rules place hands by hand)."""
    kw.setdefault("human", HumanMotion(reaction=False))
    return HrcModel(line_roadmap(), humans, dropoffs, ModelParams(**kw), rules=rules)


def particles(m, n=8, node=0, hand=(5.0, 5.0, 0.9), goal=0):
    probs = np.zeros(m.n_cans); probs[goal] = 1.0
    return m.make_particles(np.random.default_rng(0), n, (node, node, 0.0), [np.array(hand)],
                            np.ones(m.n_cans, bool), [probs])


def test_a_step_moves_the_arm_at_most_speed_limit_times_dt():
    m = model()
    x = particles(m)
    q0 = m.arm_config(x)
    x1, r, obs, term = m.step(x, 1, np.linspace(0, 0.9, len(x)))
    dq = np.abs(m.arm_config(x1) - q0)
    assert np.all(dq <= m.rm.vmax * m.p.dt + 1e-9)
    assert np.allclose(dq[:, 0], np.pi * 0.1)   # moves at the limit, crossing a node mid-step
    assert np.all(x1[:, m.layout.U] == 1) and np.all(x1[:, m.layout.V] == 2)


def test_reaching_a_goal_node_takes_the_can_and_pays_r_goal():
    m = model()
    x = particles(m, node=3)
    x1, r, _, term = m.step(x, 0, np.full(len(x), 0.5))
    assert np.all(m.remaining(x1)[:, 0] == False)  # noqa: E712
    assert np.allclose(r, m.p.rewards.goal + m.p.rewards.time)
    assert not term.any()


def test_brake_keeps_the_arm_still_and_pays_r_sb():
    m = model()
    x = particles(m, node=3)
    x1, r, _, _ = m.step(x, m.brake_action, np.full(len(x), 0.5))
    assert np.array_equal(m.arm_config(x1), m.arm_config(x))
    assert np.allclose(r, m.p.rewards.brake + m.p.rewards.time)


def test_moving_toward_a_can_that_is_gone_brakes():
    m = model()
    x = particles(m, node=3)
    x[:, m.layout.cans0] = 0
    x1, r, _, _ = m.step(x, 0, np.full(len(x), 0.5))
    assert np.array_equal(m.arm_config(x1), m.arm_config(x))
    assert np.allclose(r, m.p.rewards.brake + m.p.rewards.time)


def test_r_hum_fires_only_for_a_moving_arm_within_d_hum():
    m = accel_model(**LONG)
    # The arm at x = 1.2 on edge 1 -> 2 toward can 1, a hand 0.15 m ahead of it walking to
    # can 1 too: braking from full speed, the arm still moves within D_hum; standing, not.
    x = particles(m, n=2, node=0, hand=(1.35, 0.0, 0.95), goal=1)
    x[:, m.layout.U], x[:, m.layout.V], x[:, m.layout.S] = 1, 2, 1.0 / 3.0
    x[:, m.layout.HEADING] = 1
    moving, standing = x.copy(), x.copy()
    moving[:, m.layout.SPEED] = 1.0
    assert np.all(m.min_hand_distance(x) < m.p.d_hum)
    assert np.all(m.min_hand_distance(x) > m.p.contact_margin)
    _, r_move, _, _ = m.step(moving, m.brake_action, np.full(2, 0.5))
    _, r_stop, _, _ = m.step(standing, m.brake_action, np.full(2, 0.5))
    assert np.all(r_move <= m.p.rewards.human)
    assert np.allclose(r_stop, m.p.rewards.brake + m.p.rewards.time)
    x_far = particles(m, n=2, node=0)
    _, r_far, _, _ = m.step(x_far, 1, np.full(2, 0.5))
    assert np.allclose(r_far, m.p.rewards.time)


def test_a_hand_reaching_its_goal_removes_the_can_in_the_next_state():
    m = model(human=HumanMotion(noise=0.0))
    goal_point = m.rm.goal_points[1]
    x = particles(m, node=0, hand=goal_point + [0.04, 0, 0], goal=1)
    x1, _, _, _ = m.step(x, m.brake_action, np.full(len(x), 0.5))
    assert np.all(~m.remaining(x1)[:, 1])
    assert np.all(x1[:, m.layout.phase(0)] == Phase.GRASP)


def test_all_cans_gone_is_terminal():
    m = model()
    x = particles(m, node=3)
    x[:, m.layout.cans0 + 1] = 0
    _, _, _, term = m.step(x, 0, np.full(len(x), 0.5))
    assert term.all()


def test_steps_are_deterministic_given_the_random_numbers():
    m = model()
    x = particles(m)
    r = np.random.default_rng(3).random(len(x))
    a = m.step(x, 1, r)
    b = m.step(x, 1, r)
    assert all(np.array_equal(p, q) for p, q in zip(a, b))
    c = m.step(x, 1, np.roll(r, 1))
    assert not np.array_equal(a[0], c[0])   # hand noise depends on the numbers


def test_observation_changes_when_the_hand_changes_cell():
    m = model()
    x = particles(m, n=2)
    x[1, m.layout.hand(0)] += 0.2
    obs = m.observe(x)
    assert obs[0] != obs[1]


def test_upper_bound_is_above_the_rollout_value():
    """On this roadmap the rollout's discounted return never exceeds the upper bound."""
    m = model()
    x = particles(m, n=16)
    ub = m.upper_bound(x)
    value = np.zeros(len(x)); disc = np.ones(len(x)); alive = np.ones(len(x), bool)
    rand = np.random.default_rng(0)
    for depth in range(200):
        a = m.default_action(x, depth)
        x, r, _, term = m.step(x, a, rand.random(len(x)))
        value += np.where(alive, disc * r, 0.0)
        disc *= m.discount
        alive &= ~term
        if not alive.any():
            break
    assert not alive.any()
    assert np.all(value <= ub + 1e-9)
    assert np.all(value > 0)   # the rollout does take cans


def test_default_policy_brakes_when_a_hand_is_within_d_far():
    m = model()
    x = particles(m, node=0, hand=(0.1, 0.2, 0.9))
    assert np.all(m.default_action(x) == m.brake_action)


def test_uniform_stream_is_in_range_and_spread():
    u = prng.uniforms(np.random.default_rng(1).random(1000), 8)
    assert u.min() >= 0 and u.max() < 1
    assert abs(u.mean() - 0.5) < 0.02
    z = prng.normals(u)
    assert abs(z.std() - 1) < 0.1


def accel_model(amax=2 * np.pi, xs=None, goals=(4, 10)):
    rm = line_roadmap(amax=amax, xs=xs, goals=goals)
    return HrcModel(rm, [(5.0, 5.0, 0.9)], [(5.0, 6.0, 0.9)], ModelParams())


# Long edges: cans at x = 0.8 and 2.0 (nodes 1 and 2), the arm at rest at every node.
LONG = dict(xs=(0.0, 0.8, 2.0), goals=(1, 2))


def test_with_acceleration_limits_the_arm_ramps_up_and_a_brake_is_not_instant():
    m = accel_model(xs=(0.0, 3.0), goals=(1, 1))
    x = particles(m, n=2)
    q0 = m.arm_config(x)[0, 0]
    x1, _, _, _ = m.step(x, 1, np.full(2, 0.5))
    first = m.arm_config(x1)[0, 0] - q0
    assert 0 < first < np.pi * 0.1 * 0.6            # from rest: well below the speed limit
    # from rest: 1/2 alpha dt^2 of full-speed motion (the path acceleration of the law)
    assert first == pytest.approx(np.pi * 0.5 * m.rm.path_accel * 0.01)
    assert x1[0, m.layout.SPEED] == pytest.approx(m.accel_per_step)
    for _ in range(4):
        x1, _, _, _ = m.step(x1, 1, np.full(2, 0.5))
    assert x1[0, m.layout.SPEED] == pytest.approx(1.0)
    q_brake = m.arm_config(x1)[0, 0]
    x2, r, _, _ = m.step(x1, m.brake_action, np.full(2, 0.5))
    assert m.arm_config(x2)[0, 0] > q_brake          # still moving on while it brakes
    assert x2[0, m.layout.SPEED] == pytest.approx(1.0 - m.accel_per_step)
    steps = 1
    while x2[0, m.layout.SPEED] > 0:
        x2, _, _, _ = m.step(x2, m.brake_action, np.full(2, 0.5))
        steps += 1
    assert steps == int(np.ceil(1.0 / m.accel_per_step - 1e-9))


def test_a_moving_arm_that_brakes_near_a_hand_still_pays_r_hum():
    m = accel_model(**LONG)
    x = particles(m, n=2, node=0, hand=(1.35, 0.0, 0.95))
    x[:, m.layout.SPEED] = 1.0
    x[:, m.layout.HEADING] = 1
    x[:, m.layout.U], x[:, m.layout.V], x[:, m.layout.S] = 1, 2, 1.0 / 3.0
    _, r, _, _ = m.step(x, m.brake_action, np.full(2, 0.5))
    assert np.all(r <= m.p.rewards.human)


def test_a_standing_arm_touched_by_a_hand_pays_r_hum():
    m = model()
    x = particles(m, node=2, hand=(0.4, 0.0, 0.95))
    _, r, _, _ = m.step(x, m.brake_action, np.full(len(x), 0.5))
    assert np.all(r <= m.p.rewards.human)


def test_with_the_shield_an_approach_within_d_far_is_executed_as_sb():
    m = model()
    x = particles(m, n=4, node=0, hand=(0.5, 0.0, 0.95), goal=0)
    far = particles(m, n=4, node=0, hand=(5.0, 5.0, 0.9), goal=0)
    free, _, _, _, free_blocked = m.step_blocked(far, 1, np.full(len(x), 0.5))
    assert np.all(free[:, m.layout.U] >= 1) and not free_blocked.any()  # no hand near: it moves on
    x1, r, _, _, blocked = m.step_blocked(x, 1, np.full(len(x), 0.5))
    assert np.allclose(m.arm_config(x1), m.arm_config(x))      # shielded: it stays
    assert blocked.all()
    assert np.allclose(r, m.p.rewards.time + m.p.rewards.brake)
    braked, _, _, _ = m.step(x, m.brake_action, np.full(len(x), 0.5))
    assert np.allclose(x1[:, m.layout.hand(0)], braked[:, m.layout.hand(0)])  # the hand moved all the same
    assert not np.allclose(x1[:, m.layout.hand(0)], x[:, m.layout.hand(0)])
    assert np.all(m.shield_filter(x, np.full(len(x), 1)) == m.brake_action)
    # step is step_blocked without the mask, and neither leaves anything behind
    assert all(np.array_equal(p, q) for p, q in zip(m.step(x, 1, np.full(len(x), 0.5)), (x1, r)))
    assert not hasattr(m, "last_blocked")


def test_the_shield_lets_a_move_away_from_the_hand_through():
    m = model()
    x = particles(m, n=4, node=5, hand=(0.6, 0.0, 0.95), goal=0)
    before = m.min_hand_distance(x)
    x1, _, _, _, blocked = m.step_blocked(x, 1, np.full(len(x), 0.5))
    assert not blocked.any()
    assert np.all(x1[:, m.layout.U] > 5)
    assert np.all(m.min_hand_distance(x1) > before)
    assert np.all(m.shield_filter(x, np.full(len(x), 1)) == 1)


def test_a_race_the_arm_loses_waits_for_the_hand_in_the_leaf_value():
    """A can the hand reaches first keeps the arm waiting until the hand has lingered there
    (and carried the can away): the longer the hand lingers, the lower the plan's value. A
    race the arm wins does not wait."""
    brief, long = (model(human=HumanMotion(linger=linger)) for linger in (0.4, 2.0))
    # The hand is at can 0 already (the arm at node 0 loses it), can 1 stays for the arm.
    x = particles(brief, n=2, node=0, hand=(0.8, 0.0, 0.93), goal=0)
    assert np.all(long.race_value(x) < brief.race_value(x) - 1.0)
    far = particles(brief, n=2, node=3, hand=(5.0, 5.0, 0.9), goal=0)
    assert np.allclose(long.race_value(far), brief.race_value(far))


def slow_model(rules=DecisionRules(), **kw):
    """The line roadmap with acceleration limits (0.1 of full speed per step): from rest
    the arm covers less in a step than the hand does."""
    base = line_roadmap(**kw)
    rm = RoadmapArrays(base.nodes, base.ee, base.dist, base.next_hop, base.goal_nodes,
                       base.goal_points, base.vmax, base.cap_a, base.cap_b, base.cap_r,
                       base.clearance, acceleration_limits=base.vmax)
    return HrcModel(rm, ((5.0, 5.0, 0.9),), ((5.0, 6.0, 0.9),),
                    ModelParams(human=HumanMotion(reaction=False)), rules=rules)


def test_the_relative_shield_lets_a_standing_arm_step_aside_from_an_approaching_hand():
    # Against `now` every move looks like an approach while the hand walks toward the arm.
    plain, relative = slow_model(DecisionRules(shield_relative=False)), slow_model()
    # Arm at rest at node 5 (x = 1.0), the hand at x = 0.55 walking toward can 0 (x = 0.8).
    x = particles(plain, n=4, node=5, hand=(0.55, 0.0, 0.95), goal=0)
    now = plain.min_hand_distance(x)
    assert np.all((now > plain.p.d_hum + plain.p.shield_band) & (now < plain.p.d_far))
    away = np.full(len(x), 1)                              # can 1 at node 10: away from the hand
    toward = np.full(len(x), 0)
    assert np.all(plain.shield_filter(x, away) == plain.brake_action)   # nearer than now: blocked
    m = relative
    x1, _, _, _, blocked = m.step_blocked(x, away, np.full(len(x), 0.5))
    assert not blocked.any()
    braked, _, _, _ = m.step(x, np.full(len(x), m.brake_action), np.full(len(x), 0.5))
    assert np.all(m.min_hand_distance(x1) > m.min_hand_distance(braked))
    assert np.all(m.shield_filter(x, away) == 1)
    assert np.all(m.shield_filter(x, toward) == m.brake_action)     # toward the hand: still SB


def grasping_hand_in_the_band(m):
    """Arm at rest at node 5 (x = 1.0); a hand resting (grasping) 0.215 m from it, inside
    the band D_hum .. D_hum + shield_band where the plain shield allows no motion at all."""
    x = m.make_particles(np.random.default_rng(0), 4, (5, 5, 0.0), [np.array([0.664, 0.0, 0.95])],
                         np.ones(m.n_cans, bool), [np.array([1.0, 0.0])], phases=[Phase.GRASP])
    now = m.min_hand_distance(x)
    assert np.all((now > m.p.d_hum) & (now < m.p.d_hum + m.p.shield_band))
    return x, now


def test_the_relative_shield_with_the_band_escape_lets_an_arm_just_outside_d_hum_back_away():
    plain = slow_model(DecisionRules(shield_relative=False, shield_band_escape=True))
    m = slow_model(DecisionRules(shield_band_escape=True))
    x, now = grasping_hand_in_the_band(m)
    away, toward = np.full(len(x), 1), np.full(len(x), 0)
    assert np.all(plain.shield_filter(x, away) == plain.brake_action)
    assert np.all(m.shield_filter(x, away) == 1)
    x1, _, _, _ = m.step(x, away, np.full(len(x), 0.5))
    assert np.all(m.min_hand_distance(x1) > now)
    assert np.all(m.shield_filter(x, toward) == m.brake_action)


def test_without_the_band_escape_the_relative_shield_keeps_an_arm_just_outside_d_hum_standing():
    m = slow_model()
    assert not m.rules.shield_band_escape and m.rules.shield_relative
    x, _ = grasping_hand_in_the_band(m)
    assert np.all(m.shield_filter(x, np.full(len(x), 1)) == m.brake_action)
    escape = slow_model(DecisionRules(shield_band_escape=True))
    assert np.all(escape.shield_filter(x, np.full(len(x), 1)) == 1)


def test_committed_leaf_value_finishes_the_can_the_arm_heads_for_first():
    # Arm at node 6 (x = 1.2): can 0 (node 4) is 0.4 rad away, can 1 (node 10) 0.8 rad.
    m = model()
    assert m.rules.commit_heading
    x = particles(m, n=2, node=6, hand=(5.0, 5.0, 0.9))
    nearest_first = model(rules=DecisionRules(commit_heading=False)).race_value(x)
    x[:, m.layout.HEADING] = 0           # heading for the nearer can: the same plan
    assert np.allclose(m.race_value(x), nearest_first)
    x[:, m.layout.HEADING] = 1           # heading for the farther can: 0.8 + 1.2 rad, not 0.4 + 1.2
    assert np.all(m.race_value(x) < nearest_first - 1.0)
    x[:, m.layout.HEADING] = -1          # no heading: nearest-first
    assert np.allclose(m.race_value(x), nearest_first)


def test_with_committed_leaves_one_step_toward_either_can_is_valued_by_that_can():
    """Without commit_heading both children of the root lead to the same nearest-first plan
    (their values differ only by the one step); with it they value their own can first."""
    m = slow_model()     # from rest the arm covers 0.016 rad: can 0 stays the nearer one
    nearest_first = slow_model(DecisionRules(commit_heading=False))
    x = particles(m, n=2, node=5, hand=(5.0, 5.0, 0.9))   # 0.2 rad from can 0, 1.0 from can 1
    toward0, _, _, _ = m.step(x, 0, np.full(len(x), 0.5))
    toward1, _, _, _ = m.step(x, 1, np.full(len(x), 0.5))
    plain = nearest_first.race_value(toward0) - nearest_first.race_value(toward1)
    committed = m.race_value(toward0) - m.race_value(toward1)
    assert np.all(committed > plain + 1.0)


def test_the_stopping_shield_brakes_an_arm_that_could_not_stop_outside_d_hum_any_later():
    # Arm at x = 1.4, mid-edge, at half speed toward can 1 (x = 2.0); a hand rests by that
    # can. One step on, the arm is still beyond D_far of the hand, but braking from the new
    # speed (0.1 of full speed per step in this model) would carry it within D_hum.
    one_step = slow_model(DecisionRules(shield_stopping=False), **LONG)
    m = slow_model(DecisionRules(stopping_margin=0.0), **LONG)
    x = m.make_particles(np.random.default_rng(0), 2, (1, 2, 0.5), [np.array([2.12, 0.0, 0.95])],
                         np.ones(m.n_cans, bool), [np.array([0.0, 1.0])], phases=[Phase.GRASP],
                         speed=0.5, heading=1)
    after, _, _, _ = one_step.step(x, np.full(len(x), 1), np.full(len(x), 0.5))
    assert np.all(m.min_hand_distance(after) > m.p.d_far)
    braking = after.copy()
    closest = []
    while np.any(braking[:, m.layout.SPEED] > 0):
        braking, _, _, _ = m.step(braking, np.full(len(x), m.brake_action), np.full(len(x), 0.5))
        closest.append(m.min_hand_distance(braking))
    assert np.all(np.min(closest, axis=0) < m.p.d_hum)
    assert np.all(one_step.shield_filter(x, np.full(len(x), 1)) == 1)  # the one-step test passes it
    assert np.all(m.shield_filter(x, np.full(len(x), 1)) == m.brake_action)
    # far from the hand the same move goes through
    far = x.copy()
    far[:, m.layout.hand(0)] = (5.0, 5.0, 0.9)
    assert np.all(m.shield_filter(far, np.full(len(x), 1)) == 1)


def test_the_stopping_margin_brakes_a_move_whose_stop_ends_just_outside_d_hum():
    """A brake that the model stops just outside D_hum is blocked once D_hum is grown by the
    margin (the world's arm stops a little later than the model's)."""
    m = slow_model(DecisionRules(stopping_margin=0.0), **LONG)
    margin = slow_model(**LONG)
    assert margin.rules.stopping_margin == pytest.approx(0.03)
    x0 = m.make_particles(np.random.default_rng(0), 1, (1, 2, 0.5), [np.array([5.0, 5.0, 0.9])],
                          np.ones(m.n_cans, bool), [np.array([0.0, 1.0])], phases=[Phase.GRASP],
                          speed=0.5, heading=1)
    after, _, _, _ = m.step(x0, np.array([1]), np.array([0.5]))
    stop = after.copy()
    while stop[0, m.layout.SPEED] > 0:
        stop, _, _, _ = m.step(stop, np.array([m.brake_action]), np.array([0.5]))
    # a resting hand 1 cm beyond D_hum of where the arm stands after the move and its brake
    ee = m.ee_position(stop)[0]
    hand = ee + np.array([m.p.d_hum + 0.01, 0.0, 0.0])
    for _ in range(60):   # place the hand by its clearance to the arm's capsules
        probe = stop.copy(); probe[:, m.layout.hand(0)] = hand
        gap = float(m.min_hand_distance(probe)[0]) - (m.p.d_hum + 0.01)
        if abs(gap) < 1e-4:
            break
        hand = hand - np.array([gap, 0.0, 0.0])
    assert abs(gap) < 1e-4
    x = x0.copy(); x[:, m.layout.hand(0)] = hand
    assert m.shield_filter(x, np.array([1]))[0] == 1                  # stops outside D_hum
    assert margin.shield_filter(x, np.array([1]))[0] == m.brake_action   # not outside D_hum + 3 cm


def test_the_hand_clearance_errs_on_the_safe_side_of_the_capsules_by_at_most_the_cover_error():
    """The model's clearance (covering spheres, compiled) against the exact capsule distance,
    for slanted capsules at the roadmap nodes and two hands anywhere around them."""
    rng = np.random.default_rng(3)
    base = line_roadmap()
    n, links = len(base.nodes), 3
    cap_a = rng.uniform(-0.5, 0.5, (n, links, 3))
    cap_b = cap_a + rng.uniform(-0.3, 0.3, (n, links, 3))
    radii = np.array([0.06, 0.05, 0.04])
    rm = RoadmapArrays(base.nodes, base.ee, base.dist, base.next_hop, base.goal_nodes,
                       base.goal_points, base.vmax, cap_a, cap_b, radii, base.clearance)
    m = HrcModel(rm, [(0, 0, 0), (0, 0, 0)], [(0, 0, 0), (0, 0, 0)], ModelParams())
    k = 400
    x = np.zeros((k, m.layout.width))
    x[:, m.layout.U] = x[:, m.layout.V] = rng.integers(0, n, k)
    for h in range(2):
        x[:, m.layout.hand(h)] = rng.uniform(-0.8, 0.8, (k, 3))
    exact = np.full(k, np.inf)
    for h in range(2):
        p = x[:, m.layout.hand(h)][:, None, :]
        u = x[:, m.layout.U].astype(int)
        a, b = cap_a[u], cap_b[u]
        t = np.clip(np.einsum("kli,kli->kl", p - a, b - a) / np.einsum("kli,kli->kl", b - a, b - a), 0, 1)
        d = np.linalg.norm(p - (a + t[..., None] * (b - a)), axis=2) - radii
        exact = np.minimum(exact, d.min(axis=1) - m.p.hand_radius)
    # the roadmap's exact capsule clearance (predict_then_act's) is the same distance
    u = x[:, m.layout.U].astype(int)
    hands = x[:, np.r_[m.layout.hand(0), m.layout.hand(1)]].reshape(k, 2, 3)
    capsule = np.array([rm.capsule_clearance(hands[i], m.p.hand_radius)[u[i]] for i in range(k)])
    assert np.allclose(capsule, exact, atol=1e-12)
    got = m.min_hand_distance(x)
    assert np.all(got <= exact + 1e-12)
    assert np.all(got >= exact - (np.sqrt(2) - 1) * radii.max() - 1e-12)
    assert np.mean(got < exact - 1e-3) > 0.5   # the cover's error is there, not zero
    one = m.arm_hand_distance(x, 1)
    assert np.all(got <= one) and np.any(got < one)


def test_despot_searches_the_nearest_cans_its_heading_and_the_brake():
    from hrc_planner.pomdp.planners import DespotPlanner
    m = HrcModel(line_roadmap(goals=(2, 4, 6, 8, 10)), ((5.0, 5.0, 0.9),), ((5.0, 6.0, 0.9),),
                 ModelParams())
    n = len(m.rm.nodes)
    indptr = np.r_[0, np.cumsum([1 if k in (0, n - 1) else 2 for k in range(n)])]
    indices = np.concatenate([[k + 1] if k == 0 else [k - 1] if k == n - 1 else [k - 1, k + 1]
                              for k in range(n)])
    state = particles(m, node=3)[0].copy()
    remaining = np.ones(m.n_cans, bool)
    near = DespotPlanner(m, indptr, indices, max_targets=2)
    assert near.candidate_actions(state, remaining).tolist() == [0, 1, m.brake_action]
    state[m.layout.HEADING] = 4                  # heading for the far can: it stays a choice
    assert near.candidate_actions(state, remaining).tolist() == [0, 1, 4, m.brake_action]
    remaining[0] = False                         # a can that is gone is not one
    assert near.candidate_actions(state, remaining).tolist() == [1, 2, 4, m.brake_action]
    assert DespotPlanner(m, indptr, indices, max_targets=0).candidate_actions(state, remaining) is None
    assert DespotPlanner(m, indptr, indices, max_targets=5).candidate_actions(state, remaining) is None


def test_with_the_worlds_monitor_in_the_model_the_arm_slows_near_a_hand_and_stops_next_to_it():
    def travel(ssm, hand, steps=10):
        rm = line_roadmap(amax=2 * np.pi, xs=(0.0, 3.0), goals=(1, 1))
        m = HrcModel(rm, [hand], [(5.0, 6.0, 0.9)], ModelParams(ssm=ssm))
        x = particles(m, n=2, hand=hand)
        q0 = m.arm_config(x)[0, 0]
        for _ in range(steps):
            x, _, _, _ = m.step(x, 1, np.full(2, 0.5))
        return m.arm_config(x)[0, 0] - q0
    far = (-50.0, 50.0, 0.9)
    assert travel(True, far) == travel(False, far) > 0.5      # nobody near: the same motion
    ahead = (2.0, 0.4, 0.9)
    assert 0.0 < travel(True, ahead) < 0.9 * travel(False, ahead)
    assert travel(True, (0.1, 0.12, 0.9), steps=3) == 0.0     # a hand at the arm: it stands


# -- the team's reward: a can the person takes counts as the robot's (Rewards.person_goal) --
def team(person_goal=100.0, humans=((0.8, 0.08, 0.9),), dropoffs=((0.8, 1.0, 0.9),), vmax=np.pi):
    return HrcModel(line_roadmap(vmax=vmax), humans, dropoffs,
                    ModelParams(rewards=Rewards(person_goal=person_goal)))


def test_a_can_the_person_takes_pays_the_team_reward_and_nothing_with_the_papers_reward():
    # The hand is 0.08 m from can 0 (x = 0.8), reaching for it: it takes it in this step.
    for person_goal in (100.0, 0.0):
        m = team(person_goal)
        x = particles(m, n=4, node=0, hand=(0.8, 0.08, 0.9), goal=0)
        x1, r, _, _ = m.step(x, m.brake_action, np.full(len(x), 0.5))
        assert np.all(~m.remaining(x1)[:, 0])
        assert np.allclose(r, m.p.rewards.time + m.p.rewards.brake + person_goal)


def test_the_team_value_leaves_the_can_a_person_reaches_for_to_them():
    # A slow arm (0.5 rad/s) at node 7 (x = 1.4), 12 steps from either can; the hand is 1 m
    # from can 0 (19 steps) and reaches for it. Taking it first wastes the person's reach,
    # and the arm then needs 24 more steps for can 1; leaving it, the table is clear at 19.
    m, paper = team(vmax=0.5), team(0.0, vmax=0.5)
    x = particles(m, n=2, node=7, hand=(0.8, 1.0, 0.9), goal=0)
    steal, leave = x.copy(), x.copy()
    steal[:, m.layout.HEADING], leave[:, m.layout.HEADING] = 0, 1
    assert np.all(m.race_value(leave) > m.race_value(steal) + 10.0)
    # The paper's reward counts only the robot's cans: stealing the can is worth more.
    assert np.all(paper.race_value(steal) > paper.race_value(leave) + 10.0)


def test_the_team_value_counts_the_cans_the_person_takes_after_the_arm_runs_out():
    # An arm that cannot reach any can (inf arrival) still gets the person's takes.
    m = team()
    x = particles(m, n=1, node=7, hand=(0.8, 1.0, 0.9), goal=0)
    steps = np.full((1, m.n_cans), np.inf)
    k = len(x)
    v = kernels.team_value(steps, np.ones((1, m.n_cans), bool), np.array([-1]),
                           np.zeros((1, 1), np.int64), np.full((1, 1), int(Phase.REACH)),
                           np.zeros((1, 1)), x[:, m.layout.hand(0)].reshape(k, 1, 3),
                           m.rm.goal_points, m.goal_to_goal_steps, m.dropoffs,
                           m._reach_steps, m._race_params, np.zeros((1, 0)),
                           np.zeros((1, 0), np.int64), np.zeros(1), m.ee_position(x),
                           np.zeros((1, 0, 7)))
    assert v[0] > 0.5 * m.p.rewards.person_goal * m.discount ** 40


def test_the_upper_bound_holds_when_the_person_clears_the_table():
    """The arm never moves; the person takes both cans: the return stays below the bound."""
    m = team(humans=((0.8, 0.3, 0.9),), dropoffs=((0.8, 0.5, 0.9),))
    x = particles(m, n=16, node=0, hand=(0.8, 0.3, 0.9), goal=0)
    ub = m.upper_bound(x)
    value = np.zeros(len(x)); disc = np.ones(len(x)); alive = np.ones(len(x), bool)
    rand = np.random.default_rng(0)
    for _ in range(400):
        x, r, _, term = m.step(x, np.full(len(x), m.brake_action), rand.random(len(x)))
        value += np.where(alive, disc * r, 0.0)
        disc *= m.discount
        alive &= ~term
        if not alive.any():
            break
    assert not alive.any()            # the person took every can
    assert np.all(value <= ub + 1e-9)
    # ... and the bound is that of the person's takes, not of the arm's alone
    arm_only = team(0.0, humans=((0.8, 0.3, 0.9),), dropoffs=((0.8, 0.5, 0.9),))
    assert np.all(ub > arm_only.upper_bound(x) + 1.0)


# -- a known future (HrcModel.set_replay): the clairvoyant planner's model ------------------
def scripted_future(m, steps=30, take_at=5, can=0):
    """The hand walks from (0.8, 0.3) to can 0 at x = 0.8 and takes it at step take_at."""
    fut = np.zeros((1, steps + 1, 7))
    y = np.linspace(0.3, 0.0, take_at + 1)
    fut[0, :, 0], fut[0, :, 2] = 0.8, 0.9
    fut[0, :take_at + 1, 1] = y
    fut[0, :, 3] = can
    fut[0, :, 4] = np.where(np.arange(steps + 1) < take_at, int(Phase.REACH), int(Phase.CARRY))
    fut[0, :, 6] = -1
    fut[0, take_at, 6] = can
    return fut


def test_a_known_future_moves_the_hands_and_takes_its_cans_in_the_search():
    m = team(humans=((0.8, 0.3, 0.9),), dropoffs=((0.8, 1.0, 0.9),))
    fut = scripted_future(m)
    m.set_replay(fut)
    x = particles(m, n=3, node=0, hand=(0.8, 0.3, 0.9), goal=1)
    for k in range(1, 7):
        x, r, _, _ = m.step(x, m.brake_action, np.full(len(x), 0.5))
        assert np.allclose(x[:, m.layout.hand(0)], fut[0, k, :3])
        assert np.all(x[:, m.layout.goal(0)] == 0)
        took = k == 5
        assert np.all(m.remaining(x)[:, 0] == (not took if k <= 5 else False))
        assert np.allclose(r, m.p.rewards.time + m.p.rewards.brake
                           + (m.p.rewards.person_goal if took else 0.0))
    m.set_replay(None)     # the model's people again: the hand walks on from where it is
    y, _, _, _ = m.step(x, m.brake_action, np.full(len(x), 0.5))
    assert not np.allclose(y[:, m.layout.hand(0)], fut[0, 7, :3])


def test_the_leaf_value_takes_the_known_futures_cans_when_they_are_taken():
    """A slow arm (120 steps from can 0) leaves it to the person: the sooner they take it,
    the more it is worth."""
    m = team(humans=((0.8, 0.3, 0.9),), dropoffs=((0.8, 1.0, 0.9),), vmax=0.05)
    x = particles(m, n=1, node=7, hand=(0.8, 0.3, 0.9), goal=0)
    x[:, m.layout.cans0 + 1] = 0.0            # only can 0 is left
    soon, late = scripted_future(m, take_at=3), scripted_future(m, take_at=25)
    m.set_replay(soon)
    v_soon = m.race_value(x)
    m.set_replay(late)
    v_late = m.race_value(x)
    assert np.all(v_soon > v_late + 10.0)
    with pytest.raises(ValueError):
        m.set_replay(np.zeros((2, 5, 7)))     # one person in this model


def test_a_move_that_must_stop_to_turn_back_already_heads_for_its_target():
    """Moving fast toward can 1, the arm must stop before it can go back to can 0: the step
    decelerates as a brake would, but the state heads for can 0, so the leaf value tells
    "turn back to can 0" apart from the brake and from going on."""
    m = accel_model(xs=(0.0, 0.8, 2.0), goals=(1, 2))
    x = particles(m, n=2, node=1)
    for _ in range(6):                    # from can 0's node toward can 1, up to speed
        x, _, _, _ = m.step(x, 1, np.full(2, 0.5))
    assert x[0, m.layout.SPEED] > m.accel_per_step and x[0, m.layout.HEADING] == 1
    back, _, _, _ = m.step(x, 0, np.full(2, 0.5))
    brake, _, _, _ = m.step(x, m.brake_action, np.full(2, 0.5))
    assert np.allclose(m.arm_config(back), m.arm_config(brake))   # the same deceleration
    assert np.all(back[:, m.layout.HEADING] == 0) and np.all(brake[:, m.layout.HEADING] == 1)
    assert not np.allclose(m.race_value(back), m.race_value(brake))


def test_past_its_first_takes_the_team_value_counts_the_rest_at_the_teams_rate():
    """On a table of 11 cans, following every take one by one (exact) and following 8 and
    counting the rest at the team's mean rate agree to a few per cent; the cut is what
    keeps a leaf's cost from growing with the table."""
    from hrc_planner.pomdp.hrc_model import TEAM_EVENTS
    rm = line_roadmap(n=12, goals=tuple(range(1, 12)))
    m = HrcModel(rm, [(0.5, 1.0, 0.9)], [(0.5, 1.5, 0.9)], ModelParams())
    assert m.n_cans > TEAM_EVENTS
    x = particles(m, n=4, node=0, hand=(0.5, 1.0, 0.9), goal=5)
    cut = m.race_value(x)
    exact_params = m._race_params.copy()
    exact_params["max_events"] = 1000
    k = len(x)
    exact = kernels.team_value(
        m.arrival_steps(x), m.remaining(x), x[:, m.layout.HEADING].astype(np.int64),
        x[:, [m.layout.goal(0)]].astype(np.int64), x[:, [m.layout.phase(0)]].astype(np.int64),
        x[:, [m.layout.timer(0)]], x[:, m.layout.hand(0)].reshape(k, 1, 3), m.rm.goal_points,
        m.goal_to_goal_steps, m.dropoffs, m._reach_steps, exact_params, m._sched_t,
        m._sched_can, x[:, m.layout.step_col], m.ee_position(x), m._tables.replay)
    assert not np.allclose(cut, exact)
    assert np.allclose(cut, exact, rtol=0.05)


def parked(m, x, hand):
    """Rows x with the one hand standing at `hand` (pausing, for longer than any plan)."""
    x = x.copy()
    x[:, m.layout.hand(0)] = hand
    x[:, m.layout.phase(0)] = Phase.IDLE
    x[:, m.layout.timer(0)] = 100.0
    return x


def test_under_the_monitor_the_team_value_times_the_arm_slower_near_a_hand():
    # Arm at node 7 (x = 1.4), 0.6 rad from can 0 (x = 0.8) and can 1 (x = 2.0). At full speed
    # either way ties; a person standing 0.35 m beside can 1 holds the arm back there.
    plain = team(vmax=0.5)
    watched = HrcModel(line_roadmap(vmax=0.5), ((0.8, 0.08, 0.9),), ((0.8, 1.0, 0.9),),
                       ModelParams(rewards=Rewards(person_goal=100.0), ssm_leaf=True))
    x = parked(plain, particles(plain, n=2, node=7), (2.0, 0.35, 0.9))
    to0, to1 = x.copy(), x.copy()
    to0[:, plain.layout.HEADING], to1[:, plain.layout.HEADING] = 0, 1
    assert np.allclose(plain.race_value(to0), plain.race_value(to1))
    assert np.all(watched.race_value(to0) > watched.race_value(to1) + 5.0)
    assert np.all(watched.race_value(to1) < plain.race_value(to1) - 5.0)
    # A hand beyond the distance at which the monitor admits full speed costs nothing.
    far = parked(plain, to1, (2.0, 3.0, 0.9))
    assert np.allclose(watched.race_value(far), plain.race_value(far))


def test_a_reacting_hand_waits_while_the_arm_is_at_its_can_and_slows_near_a_moving_arm():
    # Can 0's grasp point is at x = 0.8 (node 4); the hand 0.3 m from it reaches for it.
    plain = HrcModel(line_roadmap(), ((0.8, 0.3, 0.9),), ((0.8, 1.0, 0.9),),
                     ModelParams(rewards=Rewards(person_goal=100.0),
                                 human=HumanMotion(noise=0.0, reaction=False)))
    react = HrcModel(line_roadmap(), ((0.8, 0.3, 0.9),), ((0.8, 1.0, 0.9),),
                     ModelParams(rewards=Rewards(person_goal=100.0),
                                 human=HumanMotion(noise=0.0, reaction=True)))
    stride = react.p.human.speed * react.p.dt
    at_can = particles(react, n=2, node=5, hand=(0.8, 0.3, 0.9), goal=0)   # tool 0.2 m from it
    x1, *_ = react.step(at_can, react.brake_action, np.full(2, 0.5))
    assert np.allclose(x1[:, react.layout.hand(0)], at_can[:, react.layout.hand(0)])
    y1, *_ = plain.step(at_can, plain.brake_action, np.full(2, 0.5))
    assert np.allclose(at_can[:, plain.layout.hand(0)][:, 1] - y1[:, plain.layout.hand(0)][:, 1],
                       stride, atol=0.01)
    # The arm standing 0.6 m from the can (node 7): the hand goes on at full speed.
    far = particles(react, n=2, node=7, hand=(0.8, 0.3, 0.9), goal=0)
    x2, *_ = react.step(far, react.brake_action, np.full(2, 0.5))
    assert np.allclose(np.abs(x2[:, react.layout.hand(0)][:, 1] - 0.3), stride, atol=1e-9)
