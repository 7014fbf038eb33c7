"""Fixtures shared by the hrc_prm tests: an independent pybullet world."""

import numpy as np
import pytest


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
