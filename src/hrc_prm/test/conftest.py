"""Fixtures shared by the hrc_prm tests: an independent pybullet world, a small roadmap."""

import itertools

import numpy as np
import pytest

from hrc_prm.robot import CAPSULES, SELF_PAIRS

# pybullet link index of each capsule: capsules of DH frame f live in URDF link f, which is
# pybullet link f - 1 (base_link is -1); the gripper (frame 6) is on the flange link (6).
CAPSULE_LINK = [6 if c.frame == 6 else c.frame - 1 for c in CAPSULES]


def covered_link_pairs():
    """Link pairs all of whose capsule pairs hrc_prm checks (so pybullet can re-check them)."""
    pairs = {frozenset(p) for p in SELF_PAIRS}
    links = sorted(set(CAPSULE_LINK))
    out = []
    for la, lb in itertools.combinations(links, 2):
        ca = [i for i, l in enumerate(CAPSULE_LINK) if l == la]
        cb = [i for i, l in enumerate(CAPSULE_LINK) if l == lb]
        if all(frozenset((i, j)) in pairs for i in ca for j in cb):
            out.append((la, lb))
    return out


class BulletWorld:
    """pybullet (DIRECT) with the generated URDF, the table box and the can cylinders."""

    def __init__(self, robot, scenario=None):
        import pybullet as p
        self.p = p
        self.cid = p.connect(p.DIRECT)
        pos, quat = robot.base_pose()
        self.robot = p.loadURDF(robot.urdf_path(), pos.tolist(), quat.tolist(),
                                useFixedBase=True, physicsClientId=self.cid)
        self.n_joints = p.getNumJoints(self.robot, physicsClientId=self.cid)
        self.link = {p.getJointInfo(self.robot, j, physicsClientId=self.cid)[12].decode(): j
                     for j in range(self.n_joints)}
        self.table = None
        self.cans = {}
        self.self_pairs = covered_link_pairs()
        if scenario is not None:
            t = scenario.table
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=(t.size / 2).tolist(),
                                         physicsClientId=self.cid)
            self.table = p.createMultiBody(0, col, basePosition=t.center.tolist(),
                                           physicsClientId=self.cid)
            for c in scenario.cans:
                col = p.createCollisionShape(p.GEOM_CYLINDER, radius=c.radius, height=c.height,
                                             physicsClientId=self.cid)
                centre = c.position + [0, 0, c.height / 2]
                self.cans[c.id] = p.createMultiBody(0, col, basePosition=centre.tolist(),
                                                    physicsClientId=self.cid)

    def set_q(self, q):
        for j in range(6):
            self.p.resetJointState(self.robot, j, float(q[j]), physicsClientId=self.cid)

    def tcp(self, q):
        self.set_q(q)
        st = self.p.getLinkState(self.robot, self.link["tcp"], computeForwardKinematics=True,
                                 physicsClientId=self.cid)
        return np.array(st[4])

    def min_distance(self, body, max_dist=1.0, skip_base=True):
        """Closest distance between the arm's links (not the bolted base) and a body."""
        best = np.inf
        for link in range(self.n_joints):
            pts = self.p.getClosestPoints(self.robot, body, max_dist, linkIndexA=link,
                                          physicsClientId=self.cid)
            for pt in pts:
                best = min(best, pt[8])
        if not skip_base:
            for pt in self.p.getClosestPoints(self.robot, body, max_dist, linkIndexA=-1,
                                              physicsClientId=self.cid):
                best = min(best, pt[8])
        return best

    def violations(self, q, d_obs, self_margin, tol=2e-3):
        """Independent check of one configuration: (scene clearance, self clearance), each the
        smallest pybullet distance below the required value (+inf when none is)."""
        p = self.p
        self.set_q(q)
        scene = np.inf
        for body in [self.table] + list(self.cans.values()):
            for pt in p.getClosestPoints(self.robot, body, d_obs - tol,
                                         physicsClientId=self.cid):
                if pt[3] == -1 and body == self.table:
                    continue            # the base is bolted to the table
                scene = min(scene, pt[8])
        selfd = np.inf
        for la, lb in self.self_pairs:
            for pt in p.getClosestPoints(self.robot, self.robot, self_margin - tol,
                                         linkIndexA=la, linkIndexB=lb,
                                         physicsClientId=self.cid):
                selfd = min(selfd, pt[8])
        return scene, selfd

    def close(self):
        self.p.disconnect(self.cid)


@pytest.fixture
def bullet_world():
    worlds = []

    def make(robot, scenario=None):
        w = BulletWorld(robot, scenario)
        worlds.append(w)
        return w

    yield make
    for w in worlds:
        w.close()


@pytest.fixture(scope="session")
def prm_cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("hrc_prm_cache")


@pytest.fixture(scope="session")
def small_roadmap(prm_cache_dir):
    """A 300-node default roadmap, built once per test session into a temporary cache."""
    from hrc_prm.roadmap import load_or_build
    from hrc_prm.scenario import load_scenario
    return load_or_build(load_scenario("default"), n_prm=300, k=10, seed=0,
                         cache_dir=prm_cache_dir, log=None)
