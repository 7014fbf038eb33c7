"""Roadmap build and queries; every edge re-checked by pybullet."""

import math

import numpy as np
import pytest

from hrc_prm.collision import ClearanceModel
from hrc_prm.robot import SELF_MARGIN, RobotModel
from hrc_prm.roadmap import RoadmapError, build_roadmap
from hrc_prm.scenario import can_grasp_point, load_scenario

RECHECK_STEP = 0.03      # rad, max joint step of the independent re-check


@pytest.fixture(scope="module")
def scen():
    return load_scenario("default")


def test_structure(small_roadmap, scen):
    rm = small_roadmap
    n = rm.n_nodes
    assert 250 <= n <= 300 and rm.nodes.shape == (n, 6) and rm.ee.shape == (n, 3)
    assert rm.indptr.shape == (n + 1,) and rm.indptr[-1] == rm.indices.size
    assert rm.goal_ids == scen.can_ids and rm.goal_nodes.shape == (6,)
    assert rm.dist.shape == (6, n) and rm.next_hop.shape == (6, n)
    assert rm.meta["components"] >= 1
    # undirected: j in N(i) iff i in N(j), weights are the joint-space lengths
    for i in range(n):
        for j, w in zip(rm.neighbors(i), rm.neighbor_weights(i)):
            assert i in rm.neighbors(j)
            assert w == pytest.approx(np.linalg.norm(rm.nodes[i] - rm.nodes[j]))
    robot = RobotModel.for_scenario(scen)
    np.testing.assert_allclose(rm.ee, robot.fk_ee(rm.nodes))
    np.testing.assert_allclose(rm.nodes[rm.start_node], robot.home)
    assert np.all(robot.within_limits(rm.nodes))


def test_goal_nodes_grasp_their_can(small_roadmap, scen):
    for g, cid in enumerate(small_roadmap.goal_ids):
        ee = small_roadmap.ee[small_roadmap.goal_nodes[g]]
        assert np.linalg.norm(ee - can_grasp_point(scen.can(cid))) < scen.distances.d_g
        assert small_roadmap.goal_index(cid) == g
    with pytest.raises(KeyError, match="can_42"):
        small_roadmap.goal_index("can_42")


def test_next_hops_reach_goals_with_stored_distance(small_roadmap):
    rm = small_roadmap
    assert np.all(np.isfinite(rm.dist))          # one component: every node reaches every goal
    for g in range(len(rm.goal_ids)):
        assert rm.next_toward(g, int(rm.goal_nodes[g])) == -1
        assert rm.distance_to(g, int(rm.goal_nodes[g])) == 0.0
        for start in [rm.start_node] + list(range(0, rm.n_nodes, 7)):
            path = rm.path_to_goal(g, start)
            assert path[-1] == rm.goal_nodes[g]
            length = sum(np.linalg.norm(rm.nodes[a] - rm.nodes[b])
                         for a, b in zip(path[:-1], path[1:]))
            assert length == pytest.approx(rm.distance_to(g, start), rel=1e-9, abs=1e-12)
            for a, b in zip(path[:-1], path[1:]):
                assert b in rm.neighbors(a)


def test_distances_match_an_independent_dijkstra(small_roadmap):
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra
    rm = small_roadmap
    A = csr_matrix((rm.weights, rm.indices, rm.indptr), shape=(rm.n_nodes, rm.n_nodes))
    d = dijkstra(A, directed=False, indices=rm.goal_nodes)
    np.testing.assert_allclose(d, rm.dist, rtol=1e-9)


def test_every_edge_is_clear_for_pybullet(small_roadmap, scen, bullet_world):
    """Independent re-check: every edge sampled at RECHECK_STEP, pybullet closest points to
    the table box and can cylinders (>= D_obs) and between checked link pairs."""
    robot = RobotModel.for_scenario(scen)
    world = bullet_world(robot, scen)
    assert len(world.self_pairs) >= 8
    d_obs = scen.distances.d_obs
    worst_scene, worst_self, checked = np.inf, np.inf, 0
    for i, j in small_roadmap.edges():
        for q in small_roadmap.edge_path(i, j, RECHECK_STEP):
            s, t = world.violations(q, d_obs, SELF_MARGIN)
            worst_scene, worst_self = min(worst_scene, s), min(worst_self, t)
            checked += 1
    assert checked > 20 * small_roadmap.n_edges
    assert worst_scene == np.inf, f"an edge comes within {worst_scene:.4f} m of the scene"
    assert worst_self == np.inf, f"an edge self-approaches to {worst_self:.4f} m"


def test_rejected_edges_do_collide_for_pybullet(scen, bullet_world):
    """The re-check is not vacuous: edges the certifier rejects mostly collide in pybullet."""
    robot = RobotModel.for_scenario(scen)
    cm = ClearanceModel(robot, scen)
    world = bullet_world(robot, scen)
    rng = np.random.default_rng(5)
    Q = rng.uniform(robot.joint_lower, robot.joint_upper, (2000, 6))
    Q = Q[cm.margins(Q).min(axis=1) >= 0][:1200]
    qa, qb = Q[:600], Q[600:1200]
    ok, _ = cm.check_edges(qa, qb)
    bad = np.nonzero(~ok)[0][:25]
    assert bad.size >= 10
    hits = 0
    for e in bad:
        n = int(math.ceil(np.abs(qb[e] - qa[e]).max() / RECHECK_STEP)) + 1
        for t in np.linspace(0, 1, n):
            s, u = world.violations(qa[e] + t * (qb[e] - qa[e]), scen.distances.d_obs,
                                    SELF_MARGIN)
            if s < np.inf or u < np.inf:
                hits += 1
                break
    assert hits >= 0.6 * bad.size


def test_query_api(small_roadmap):
    rm = small_roadmap
    q = rm.nodes[17] + 1e-3
    assert rm.nearest(q) == 17
    Q = rm.nodes[[3, 9, 27]] - 1e-3
    np.testing.assert_array_equal(rm.nearest(Q), [3, 9, 27])
    j = int(rm.neighbors(5)[0])
    path = rm.edge_path(5, j, 0.05)
    np.testing.assert_allclose(path[0], rm.nodes[5])
    np.testing.assert_allclose(path[-1], rm.nodes[j])
    assert np.abs(np.diff(path, axis=0)).max() <= 0.05 + 1e-12
    np.testing.assert_allclose(rm.ee_position(5), rm.ee[5])


def test_build_is_deterministic_and_disconnected_goal_is_an_error(scen):
    a = build_roadmap(scen, n_prm=60, k=6, seed=3)
    b = build_roadmap(scen, n_prm=60, k=6, seed=3)
    np.testing.assert_array_equal(a.nodes, b.nodes)
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_array_equal(a.next_hop, b.next_hop)
    with pytest.raises(RoadmapError, match="not connected to the start"):
        build_roadmap(scen, n_prm=10, k=1, seed=0)
    with pytest.raises(ValueError, match="n_prm"):
        build_roadmap(scen, n_prm=3, k=5)
