"""UR5e model: URDF, FK (numpy, Pinocchio, pybullet), geometry kernels, clearances, IK."""

import math

import numpy as np
import pytest

from hrc_prm.geometry import (segment_box_distance, segment_point_distance,
                              segment_segment_distance)
from hrc_prm.robot import (JOINT_NAMES, GRASP_STANDOFF, RobotModel, UnreachableError,
                           scene_boxes)
from hrc_prm.scenario import Can, can_grasp_point, list_scenarios, load_scenario


def test_contract_attributes(robot):
    assert JOINT_NAMES[0] == "shoulder_pan_joint" and len(JOINT_NAMES) == 6
    for name in ("joint_lower", "joint_upper", "velocity_limits", "acceleration_limits", "home"):
        assert getattr(robot, name).shape == (6,)
    assert np.all(robot.joint_lower < robot.joint_upper)
    np.testing.assert_allclose(robot.velocity_limits, math.pi)   # UR5e: 180 deg/s
    assert robot.within_limits(robot.home)
    assert len(robot.model_digest()) == 64
    assert RobotModel((0, 0, 0.72), 0.0).model_digest() != robot.model_digest()


def test_urdf_loads_in_pinocchio(robot):
    import pinocchio as pin
    model = pin.buildModelFromUrdf(robot.urdf_path())
    assert model.nq == 6
    assert [model.names[i] for i in range(1, 7)] == list(JOINT_NAMES)
    np.testing.assert_allclose(model.lowerPositionLimit, robot.joint_lower)
    geom = pin.buildGeomFromUrdf(model, robot.urdf_path(), pin.GeometryType.COLLISION)
    # one cylinder and two spheres per capsule
    assert geom.ngeoms == 3 * len(robot.capsules)


def test_fk_numpy_pinocchio_pybullet_agree(robot, bullet_world):
    world = bullet_world(robot)
    rng = np.random.default_rng(1)
    Q = rng.uniform(robot.joint_lower, robot.joint_upper, (40, 6))
    ee = robot.fk_ee(Q)
    assert ee.shape == (40, 3)
    for q, p in zip(Q, ee):
        np.testing.assert_allclose(robot.fk_pinocchio(q), p, atol=1e-9)
        np.testing.assert_allclose(world.tcp(q), p, atol=1e-6)
    np.testing.assert_allclose(robot.fk_ee(Q[3]), ee[3])


def test_home_tcp_over_table(robot, scenario):
    p = robot.fk_ee(robot.home)
    t = scenario.table
    assert t.lower[0] < p[0] < t.upper[0] and p[2] > t.top_z + 0.2


def test_capsules_match_pybullet_geometry(robot, scenario, bullet_world):
    """The numpy clearance to the table equals pybullet's distance between the URDF shapes
    and a box; to cans (boxes in numpy, cylinders in pybullet) it is a lower bound."""
    world = bullet_world(robot, scenario)
    rng = np.random.default_rng(2)
    Q = rng.uniform(robot.joint_lower, robot.joint_upper, (300, 6))
    table_only = scenario.table
    mine_table = robot.distance_to_boxes(Q, scene_boxes(scenario)[:1])
    mine_cans = robot.distance_to_boxes(Q, scene_boxes(scenario)[1:])
    checked = 0
    for q, dt, dc in zip(Q, mine_table, mine_cans):
        world.set_q(q)
        pt = world.min_distance(world.table, max_dist=2.0)
        if pt > 0:   # pybullet's penetration depth is not a distance: compare when apart
            assert dt == pytest.approx(pt, abs=2e-3)
            checked += 1
        else:
            assert dt < 2e-3
        pc = min(world.min_distance(b, max_dist=2.0) for b in world.cans.values())
        if pc > 0:
            assert dc <= pc + 2e-3
            assert dc >= pc - 0.033 * (math.sqrt(2) - 1) - 2e-3
    assert checked > 100
    assert table_only is scenario.table


def _seg(rng, n):
    return rng.normal(size=(n, 3)), rng.normal(size=(n, 3))


def test_segment_kernels_against_sampling():
    rng = np.random.default_rng(3)
    n = 100
    a, b = _seg(rng, n)
    c, d = _seg(rng, n)
    t = np.linspace(0, 1, 301)
    pa = a[:, None] + t[None, :, None] * (b - a)[:, None]
    pc = c[:, None] + t[None, :, None] * (d - c)[:, None]
    brute = np.linalg.norm(pa[:, :, None] - pc[:, None, :], axis=-1).min(axis=(1, 2))
    exact = segment_segment_distance(a, b, c, d)
    assert np.all(exact <= brute + 1e-12)
    assert np.all(exact >= brute - 0.02)
    # parallel and degenerate segments
    z = np.zeros(3)
    assert segment_segment_distance(z, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]),
                                    np.array([1.0, 1, 0])) == pytest.approx(1.0)
    assert segment_segment_distance(z, z, np.array([0, 2.0, 0]), np.array([0, 2.0, 0])) \
        == pytest.approx(2.0)
    p = rng.normal(size=(n, 3))
    sp = np.linalg.norm(pa - p[:, None], axis=-1).min(axis=1)
    assert np.all(np.abs(segment_point_distance(a, b, p) - sp) < 0.02)
    lo = rng.uniform(-0.5, 0, size=(n, 3))
    hi = lo + rng.uniform(0.05, 0.6, size=(n, 3))
    box = np.linalg.norm(pa - np.clip(pa, lo[:, None], hi[:, None]), axis=-1).min(axis=1)
    ex = segment_box_distance(a, b, lo, hi)
    assert np.all(ex <= box + 1e-12)
    assert np.all(ex >= box - 0.02)
    assert np.any(ex == 0) and np.any(ex > 0.1)


def test_distance_to_sphere(robot):
    p = robot.fk_ee(robot.home)
    a, b, r = robot.link_capsules(robot.home)
    d = robot.distance_to_sphere(robot.home, p, 0.05)
    assert d == pytest.approx(np.linalg.norm(p - b[-1]) - r[-1] - 0.05)
    far = robot.distance_to_sphere(robot.home, p + [0, 5.0, 0], 0.05)
    assert far > 4.0
    Q = np.stack([robot.home] * 3)
    C = np.stack([p + [0, 1.0, 0], p + [0, 2.0, 0], p])
    dd = robot.distance_to_sphere(Q, C, 0.05)
    assert dd[0] < dd[1] and dd[2] < 0
    one_pose = robot.distance_to_sphere(robot.home, C, 0.05)      # one arm, three spheres
    np.testing.assert_allclose(one_pose, dd)


def test_scene_distance_exclude_and_batch(robot, scenario):
    q = robot.ik_grasp(scenario.can("can_4"))
    d_all = robot.distance_to_scene(q, scenario)
    d_ex = robot.distance_to_scene(q, scenario, exclude_can="can_4")
    assert d_ex >= d_all
    assert d_all >= scenario.distances.d_obs
    Q = np.stack([q, robot.home])
    np.testing.assert_allclose(robot.distance_to_scene(Q, scenario),
                               [d_all, robot.distance_to_scene(robot.home, scenario)])
    # a configuration reaching into the table is negative
    q_low = q.copy()
    q_low[1] += 0.6
    assert robot.distance_to_scene(q_low, scenario) < 0


@pytest.mark.parametrize("name", list_scenarios())
def test_ik_reaches_every_can(name):
    s = load_scenario(name)
    robot = RobotModel.for_scenario(s)
    for can in s.cans:
        q = robot.ik_grasp(can)
        p, R = robot.fk_tcp_pose(q)
        target = can_grasp_point(can) + [0, 0, GRASP_STANDOFF]
        assert np.linalg.norm(p - target) < 1e-3, can.id
        assert R[:, 2] @ [0, 0, -1] > math.cos(1e-2)
        assert robot.within_limits(q)
        assert robot.is_valid(q, s)
        assert np.linalg.norm(robot.fk_ee(q) - can_grasp_point(can)) < s.distances.d_g - 0.02


def test_side_grasp_for_an_outer_can(robot, scenario):
    can = scenario.can("can_0")
    q = robot.ik_grasp(can, approach="side")
    p, R = robot.fk_tcp_pose(q)
    assert abs(R[2, 2]) < 1e-2      # tool horizontal
    assert np.linalg.norm(p - can_grasp_point(can)) < scenario.distances.d_g
    assert robot.is_valid(q, scenario)


def test_unreachable_can_names_it(robot):
    far = Can(id="far_can", position=np.array([1.4, 0.0, 0.72]), radius=0.033, height=0.12)
    with pytest.raises(UnreachableError, match="far_can"):
        robot.ik_grasp(far, restarts=3)
    with pytest.raises(ValueError):
        robot.ik_grasp(far, approach="sideways")
