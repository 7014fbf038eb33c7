"""The UR5e: kinematics from its public DH parameters, capsule collision geometry, a
generated URDF, batched clearance queries and grasp IK.

Kinematics. Standard DH (d1 = 0.1625, a2 = -0.425, a3 = -0.3922, d4 = 0.1333, d5 = 0.0997,
d6 = 0.0996 m; alpha = pi/2, 0, 0, pi/2, -pi/2, 0), so joint angles mean what they mean on a
real UR5e controller. The end effector is a short parallel gripper: the tool centre point
(TCP) sits ``TOOL_LENGTH`` = 0.15 m along the flange z axis, between the fingertips.

Two FK paths that agree to ~1e-12 m (tested, and both against pybullet): Pinocchio on the
generated URDF (``fk_pinocchio``; also ``fk_ee`` of a single configuration, and IK) and a
batched numpy DH chain (``fk_frames``, ``fk_ee`` of (N, 6), ``link_capsules``), which the
roadmap uses because it evaluates ~10^4-10^5 configurations per batch.

Collision geometry. Each link is one or more capsules (segment + radius) fitted around the
UR5e's housings; the gripper is a capsule ending 0.02 m short of the TCP. In the URDF every
capsule is a cylinder plus two end spheres, which both pybullet and Pinocchio parse
(Pinocchio drops ``<capsule>``). Cans are measured as their bounding boxes (square, same
height), so clearances to cans are conservative by at most r(sqrt2 - 1) at the box corners
and exact over the top face; the table is an exact box.

Joint limits are a reduced, documented range in which the PRM samples well and which holds
every grasp of the shipped scenarios and the home pose (the real UR5e allows +-2 pi on every
joint): pan [-2, 2] (the table is in front; pan 0 faces +x_world with base yaw pi),
shoulder_lift [-pi, 0] (upper arm above the horizontal), elbow [-2.8, 2.8], wrist_1
[-pi - 1, 1], wrist_2 and wrist_3 [-pi, pi]. Speeds: the datasheet's 180 deg/s per joint.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .geometry import (min_segment_box_distance, segment_point_distance,
                       segment_segment_distance)
from .scenario import Can, Scenario, can_grasp_point

__all__ = ["JOINT_NAMES", "RobotModel", "UnreachableError", "TOOL_LENGTH", "CAPSULES",
           "SELF_PAIRS", "GRASP_STANDOFF", "SELF_MARGIN", "scene_boxes"]

JOINT_NAMES = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
               "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
LINK_NAMES = ("base_link", "shoulder_link", "upper_arm_link", "forearm_link",
              "wrist_1_link", "wrist_2_link", "wrist_3_link")

DH_D = np.array([0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996])
DH_A = np.array([0.0, -0.425, -0.3922, 0.0, 0.0, 0.0])
DH_ALPHA = np.array([math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0])

TOOL_LENGTH = 0.15          # flange -> TCP along the flange z axis (m)
GRASP_STANDOFF = 0.02       # TCP above the can's top centre in a top grasp (m)
SELF_MARGIN = 0.01          # required clearance between non-adjacent capsules (m)

# Reduced joint range (rad), see the module docstring.
JOINT_LOWER = np.array([-2.0, -math.pi, -2.8, -math.pi - 1.0, -math.pi, -math.pi])
JOINT_UPPER = np.array([2.0, 0.0, 2.8, 1.0, math.pi, math.pi])
# UR5e datasheet: every joint 180 deg/s. Acceleration is not on the datasheet; 2 pi rad/s^2
# (full speed in 0.5 s) is our choice, below what the UR controller accepts for movej.
VELOCITY_LIMITS = np.full(6, math.pi)
ACCELERATION_LIMITS = np.full(6, 2 * math.pi)
# Jerk is not on the datasheet either: 100 x the acceleration limit reaches it in 0.01 s (one
# world step), so a start or a stop costs a / (2 j) = 5 ms more than a trapezoid in speed.
JERK_LIMITS = 100.0 * ACCELERATION_LIMITS
# Home: upper arm up, forearm forward, tool pointing down over the table.
HOME = np.array([0.0, -1.9, 1.9, -1.5708, -1.5708, 0.0])
UR5E_MASSES = (4.0, 3.761, 8.058, 2.846, 1.37, 1.3, 0.365)


@dataclass(frozen=True)
class Capsule:
    """A segment [p0, p1] in DH frame ``frame`` (0 = base, i = after joint i, 6 = flange)."""

    name: str
    frame: int
    p0: tuple
    p1: tuple
    radius: float
    scene: bool = True      # checked against table and cans (the base is bolted to the table)


# UR5e housings: the upper arm sits 0.138 m along the shoulder axis, the forearm 0.007 m
# (0.138 - 0.131), the wrist 1 axis point at d4 = 0.1333 m.
CAPSULES = (
    Capsule("base", 0, (0, 0, 0.0), (0, 0, 0.10), 0.075, scene=False),
    Capsule("shoulder", 1, (0, 0, -0.06), (0, 0, 0.14), 0.065),
    Capsule("upper_arm", 2, (0.425, 0, 0.138), (0, 0, 0.138), 0.055),
    Capsule("elbow", 2, (0, 0, 0.007), (0, 0, 0.138), 0.05),
    Capsule("forearm", 3, (0.3922, 0, 0.007), (0, 0, 0.007), 0.045),
    Capsule("wrist_1", 3, (0, 0, 0.007), (0, 0, 0.1333), 0.045),
    Capsule("wrist_2", 4, (0, 0, 0.0), (0, 0, 0.0997), 0.045),
    Capsule("wrist_3", 5, (0, 0, 0.0), (0, 0, 0.07), 0.045),
    Capsule("gripper", 6, (0, 0, 0.0), (0, 0, TOOL_LENGTH - 0.06), 0.04),
)
_CAP_INDEX = {c.name: i for i, c in enumerate(CAPSULES)}
# Non-adjacent pairs that can meet inside the joint range.
SELF_PAIRS = tuple((_CAP_INDEX[a], _CAP_INDEX[b]) for a, b in (
    ("gripper", "base"), ("gripper", "shoulder"), ("gripper", "upper_arm"),
    ("gripper", "forearm"), ("wrist_3", "base"), ("wrist_3", "shoulder"),
    ("wrist_3", "upper_arm"), ("wrist_2", "base"), ("wrist_2", "shoulder"),
    ("wrist_2", "upper_arm"), ("wrist_1", "base"), ("forearm", "base"),
    ("forearm", "shoulder"), ("wrist_1", "shoulder"), ("gripper", "wrist_1"),
    ("elbow", "base"), ("wrist_2", "elbow"), ("wrist_3", "elbow"),
    ("gripper", "elbow"), ("wrist_3", "forearm"),
))
# Left out on purpose: wrist_3/wrist_1 and gripper/wrist_2 sit 0.01-0.015 m apart by
# construction (the wrist housings), whatever the joint angles; upper_arm/base is 0.0215 m
# apart for every shoulder_lift (the closest points are on the lift axis).


class UnreachableError(ValueError):
    """No valid grasp configuration for a can; the message names the can."""


def _dh_fixed(i: int) -> np.ndarray:
    """The constant part of DH link i: Tz(d) Tx(a) Rx(alpha)."""
    ca, sa = math.cos(DH_ALPHA[i]), math.sin(DH_ALPHA[i])
    return np.array([[1, 0, 0, DH_A[i]], [0, ca, -sa, 0], [0, sa, ca, DH_D[i]], [0, 0, 0, 1.0]])


_DH_FIXED = np.stack([_dh_fixed(i) for i in range(6)])


def _yaw_matrix(position, yaw) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = position
    return T


def scene_boxes(scenario: Scenario, exclude_can=None) -> np.ndarray:
    """Obstacle boxes (B, 2, 3) [lo, hi]: the table first, then each can's bounding box."""
    t = scenario.table
    boxes = [(t.lower, t.upper)]
    for c in scenario.cans:
        if exclude_can is not None and c.id == exclude_can:
            continue
        p = np.asarray(c.position, float)
        boxes.append((p + [-c.radius, -c.radius, 0.0], p + [c.radius, c.radius, c.height]))
    return np.array(boxes, dtype=float)


def _fmt(x) -> str:
    return " ".join(f"{float(v):.12g}" for v in np.atleast_1d(x))


def _rpy_from_z(v) -> tuple:
    """Roll-pitch-yaw of a frame whose z axis points along v (for a URDF cylinder)."""
    v = np.asarray(v, float) / np.linalg.norm(v)
    pitch = math.atan2(math.hypot(v[0], v[1]), v[2])
    yaw = math.atan2(v[1], v[0])
    return 0.0, pitch, yaw


class RobotModel:
    """UR5e placed at ``base_position`` (world, m) with ``base_yaw`` (rad) about world z."""

    joint_names = JOINT_NAMES

    def __init__(self, base_position=(0.0, 0.0, 0.0), base_yaw: float = 0.0,
                 scenario: Scenario | None = None):
        self.base_position = np.asarray(base_position, dtype=float).reshape(3)
        self.base_yaw = float(base_yaw)
        self.base_T = _yaw_matrix(self.base_position, self.base_yaw)
        self._Rb, self._tb = self.base_T[:3, :3].copy(), self.base_T[:3, 3].copy()
        self.joint_lower = JOINT_LOWER.copy()
        self.joint_upper = JOINT_UPPER.copy()
        self.velocity_limits = VELOCITY_LIMITS.copy()
        self.acceleration_limits = ACCELERATION_LIMITS.copy()
        self.jerk_limits = JERK_LIMITS.copy()
        self.home = HOME.copy()
        self.tool_length = TOOL_LENGTH
        self.capsules = CAPSULES
        self.capsule_radii = np.array([c.radius for c in CAPSULES])
        self.capsule_names = tuple(c.name for c in CAPSULES)
        self._cap_frames = np.array([c.frame for c in CAPSULES])
        self._cap_p0 = np.array([c.p0 for c in CAPSULES], float)
        self._cap_p1 = np.array([c.p1 for c in CAPSULES], float)
        self._scene_mask = np.array([c.scene for c in CAPSULES])
        self._self_pairs = np.array(SELF_PAIRS, dtype=int)
        self.scenario = scenario
        self._pin = None
        self._urdf_path = None

    @classmethod
    def for_scenario(cls, scenario: Scenario) -> "RobotModel":
        return cls(scenario.robot_base, scenario.robot_base_yaw, scenario=scenario)

    # ------------------------------------------------------------------ identity

    def model_digest(self) -> str:
        """Hash of everything that shapes a roadmap: kinematics, geometry, limits, base."""
        blob = json.dumps({
            "dh": [DH_D.tolist(), DH_A.tolist(), DH_ALPHA.tolist()],
            "tool": TOOL_LENGTH, "standoff": GRASP_STANDOFF, "self_margin": SELF_MARGIN,
            "caps": [[c.name, c.frame, list(c.p0), list(c.p1), c.radius, c.scene]
                     for c in CAPSULES],
            "pairs": [list(p) for p in SELF_PAIRS],
            "lower": self.joint_lower.tolist(), "upper": self.joint_upper.tolist(),
            "home": self.home.tolist(), "base": self.base_position.tolist(),
            "yaw": self.base_yaw,
        }, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()

    def base_pose(self):
        """(position (3,), quaternion xyzw (4,)) of the base in world, for pybullet.loadURDF."""
        h = self.base_yaw / 2
        return self.base_position.copy(), np.array([0.0, 0.0, math.sin(h), math.cos(h)])

    def within_limits(self, q, tol: float = 1e-9) -> np.ndarray:
        q = np.asarray(q, float)
        return np.all((q >= self.joint_lower - tol) & (q <= self.joint_upper + tol), axis=-1)

    # ------------------------------------------------------------------ URDF

    def urdf_text(self) -> str:
        """URDF of the arm in its base frame (place it in world with ``base_pose``)."""
        out = ['<?xml version="1.0"?>', '<robot name="ur5e_hrc">']
        for li, lname in enumerate(LINK_NAMES):
            out.append(f'  <link name="{lname}">')
            m = UR5E_MASSES[li]
            out.append(f'    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{m}"/>'
                       f'<inertia ixx="{0.01 * m:.6g}" ixy="0" ixz="0" iyy="{0.01 * m:.6g}" '
                       f'iyz="0" izz="{0.01 * m:.6g}"/></inertial>')
            # capsules of DH frame li live in link li, whose frame is F_{li-1} Rz(q_li):
            # a point p of F_li is D_li p in the link frame.
            D = np.eye(4) if li == 0 else _DH_FIXED[li - 1]
            for cap in CAPSULES:
                if cap.frame != li or li == 6:      # frame 6 (flange) geometry: below
                    continue
                p0 = D[:3, :3] @ np.array(cap.p0, float) + D[:3, 3]
                p1 = D[:3, :3] @ np.array(cap.p1, float) + D[:3, 3]
                out += self._capsule_xml(p0, p1, cap.radius)
            out.append("  </link>")
        for j in range(6):
            origin = np.eye(4) if j == 0 else _DH_FIXED[j - 1]
            xyz = origin[:3, 3]
            roll = DH_ALPHA[j - 1] if j > 0 else 0.0
            out.append(f'  <joint name="{JOINT_NAMES[j]}" type="revolute">'
                       f'<parent link="{LINK_NAMES[j]}"/><child link="{LINK_NAMES[j + 1]}"/>'
                       f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt([roll, 0, 0])}"/>'
                       f'<axis xyz="0 0 1"/><limit lower="{self.joint_lower[j]:.12g}" '
                       f'upper="{self.joint_upper[j]:.12g}" effort="150" '
                       f'velocity="{self.velocity_limits[j]:.12g}"/></joint>')
        # flange and TCP: fixed frames beyond wrist 3 (the gripper geometry is on the flange)
        D6 = _DH_FIXED[5]
        out.append('  <link name="flange">')
        out.append('    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.9"/>'
                   '<inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/>'
                   '</inertial>')
        cap = CAPSULES[_CAP_INDEX["gripper"]]
        out += self._capsule_xml(np.array(cap.p0, float), np.array(cap.p1, float), cap.radius)
        out.append('  </link>')
        out.append(f'  <joint name="flange_joint" type="fixed"><parent link="wrist_3_link"/>'
                   f'<child link="flange"/><origin xyz="{_fmt(D6[:3, 3])}" rpy="0 0 0"/></joint>')
        out.append('  <link name="tcp"><inertial><origin xyz="0 0 0" rpy="0 0 0"/>'
                   '<mass value="0.001"/><inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" '
                   'iyz="0" izz="1e-7"/></inertial></link>')
        out.append(f'  <joint name="tcp_joint" type="fixed"><parent link="flange"/>'
                   f'<child link="tcp"/><origin xyz="0 0 {TOOL_LENGTH:.12g}" rpy="0 0 0"/></joint>')
        out.append("</robot>")
        return "\n".join(out) + "\n"

    @staticmethod
    def _capsule_xml(p0, p1, r) -> list:
        mid = (p0 + p1) / 2
        length = float(np.linalg.norm(p1 - p0))
        rpy = _rpy_from_z(p1 - p0) if length > 1e-9 else (0.0, 0.0, 0.0)
        cyl = (f'<geometry><cylinder radius="{r:.12g}" length="{length:.12g}"/></geometry>')
        lines = []
        for tag in ("visual", "collision"):
            lines.append(f'    <{tag}><origin xyz="{_fmt(mid)}" rpy="{_fmt(rpy)}"/>{cyl}</{tag}>')
            for p in (p0, p1):
                lines.append(f'    <{tag}><origin xyz="{_fmt(p)}" rpy="0 0 0"/>'
                             f'<geometry><sphere radius="{r:.12g}"/></geometry></{tag}>')
        return lines

    def urdf_path(self, directory: str | None = None) -> str:
        """Write the URDF (once per content) to a cache dir and return its path."""
        if self._urdf_path and directory is None and os.path.exists(self._urdf_path):
            return self._urdf_path
        text = self.urdf_text()
        tag = hashlib.sha256(text.encode()).hexdigest()[:12]
        if directory is None:
            directory = os.environ.get("HRC_CACHE_DIR") or os.path.join(
                os.path.expanduser("~"), ".cache", "hrc")
        d = Path(directory)
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError:
            d = Path(tempfile.gettempdir())
        path = d / f"ur5e_hrc_{tag}.urdf"
        if not path.exists() or path.read_text() != text:
            tmp = path.with_suffix(f".tmp{os.getpid()}")
            tmp.write_text(text)
            os.replace(tmp, path)
        self._urdf_path = str(path)
        return self._urdf_path

    # ------------------------------------------------------------------ kinematics

    def _fk_columns(self, q: np.ndarray) -> list:
        """Frames 0..6 as (x, y, z, t) columns, each (N, 3): the DH chain written out per
        column so every step is a few elementwise ops on (N, 3) arrays (no small matmuls)."""
        n = q.shape[0]
        B = self.base_T
        x = np.broadcast_to(B[:3, 0], (n, 3))
        y = np.broadcast_to(B[:3, 1], (n, 3))
        z = np.broadcast_to(B[:3, 2], (n, 3))
        t = np.broadcast_to(B[:3, 3], (n, 3))
        frames = [(x, y, z, t)]
        c, s = np.cos(q), np.sin(q)
        for i in range(6):
            ci, si = c[:, i, None], s[:, i, None]
            x1 = ci * x + si * y                   # Rz(q)
            y1 = ci * y - si * x
            t = t + DH_D[i] * z + DH_A[i] * x1     # Tz(d) Tx(a)
            ca, sa = _DH_FIXED[i][1, 1], _DH_FIXED[i][2, 1]
            if sa == 0.0:                          # Rx(alpha)
                y2, z2 = (y1, z) if ca > 0 else (-y1, -z)
            elif ca == 0.0:
                y2, z2 = sa * z, -sa * y1
            else:
                y2, z2 = ca * y1 + sa * z, ca * z - sa * y1
            x, y, z = x1, y2, z2
            frames.append((x, y, z, t))
        return frames

    def fk_frames(self, q) -> np.ndarray:
        """World transforms of DH frames 0..6 and the TCP (7): (N, 8, 4, 4) or (8, 4, 4)."""
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        q = np.atleast_2d(q)
        if q.shape[-1] != 6:
            raise ValueError(f"q: expected 6 joint values, got shape {q.shape}")
        n = q.shape[0]
        out = np.zeros((n, 8, 4, 4))
        out[:, :, 3, 3] = 1.0
        cols = self._fk_columns(q)
        for f, (x, y, z, t) in enumerate(cols):
            out[:, f, :3, 0], out[:, f, :3, 1], out[:, f, :3, 2], out[:, f, :3, 3] = x, y, z, t
        out[:, 7] = out[:, 6]
        out[:, 7, :3, 3] += TOOL_LENGTH * out[:, 6, :3, 2]
        return out[0] if single else out

    def fk_tcp_pose(self, q):
        """TCP (position (3,), rotation (3, 3)) in world for one configuration."""
        F = self.fk_frames(np.asarray(q, float).reshape(6))
        return F[7, :3, 3].copy(), F[7, :3, :3].copy()

    def link_capsules(self, q):
        """Collision capsules in world: a, b (N, L, 3) and radii r (L,); (L, 3) for (6,)."""
        q = np.asarray(q, dtype=float)
        q2 = np.atleast_2d(q)
        if q2.shape[-1] != 6:
            raise ValueError(f"q: expected 6 joint values, got shape {q2.shape}")
        cols = self._fk_columns(q2)
        n, L = q2.shape[0], len(CAPSULES)
        a = np.empty((n, L, 3))
        b = np.empty((n, L, 3))
        for li in range(L):
            x, y, z, t = cols[self._cap_frames[li]]
            for out, p in ((a, self._cap_p0[li]), (b, self._cap_p1[li])):
                v = t.copy()
                for col, pk in ((x, p[0]), (y, p[1]), (z, p[2])):
                    if pk != 0.0:
                        v += pk * col
                out[:, li] = v
        if q.ndim == 1:
            return a[0], b[0], self.capsule_radii.copy()
        return a, b, self.capsule_radii.copy()

    def fk_ee(self, q) -> np.ndarray:
        """TCP position(s) in world: (N, 3) for (N, 6), (3,) for (6,). A single
        configuration goes through Pinocchio (~3 us), a batch through the numpy chain."""
        q = np.asarray(q, dtype=float)
        if q.shape == (6,):
            return self.fk_pinocchio(q)
        q2 = np.atleast_2d(q)
        if q2.shape[-1] != 6:
            raise ValueError(f"q: expected 6 joint values, got shape {q2.shape}")
        _, _, z, t = self._fk_columns(q2)[6]
        p = t + TOOL_LENGTH * z
        return p[0].copy() if q.ndim == 1 else p

    # ------------------------------------------------------------------ Pinocchio

    def _pinocchio(self):
        if self._pin is None:
            import pinocchio as pin
            model = pin.buildModelFromUrdf(self.urdf_path())
            data = model.createData()
            self._pin = (pin, model, data, model.getFrameId("tcp"))
        return self._pin

    def fk_pinocchio(self, q) -> np.ndarray:
        """TCP position in world from Pinocchio on the generated URDF (reference FK)."""
        pin, model, data, fid = self._pinocchio()
        pin.framesForwardKinematics(model, data, np.asarray(q, float).reshape(6))
        p = data.oMf[fid].translation
        return self._Rb @ p + self._tb

    # ------------------------------------------------------------------ clearance

    def distance_to_boxes(self, q, boxes, exact_below=np.inf) -> np.ndarray:
        """Smallest clearance (m) of the scene-checked capsules to boxes (B, 2, 3): (N,).
        Exact below ``exact_below``; above it a lower bound >= ``exact_below``."""
        a, b, r = self.link_capsules(np.atleast_2d(np.asarray(q, float)))
        m = self._scene_mask
        boxes = np.asarray(boxes, float)
        return min_segment_box_distance(a[:, m], b[:, m], r[m], boxes[:, 0], boxes[:, 1],
                                        exact_below)

    def distance_to_scene(self, q, scenario: Scenario | None = None, exclude_can=None):
        """Clearance (m) of the arm to the table and the cans (minus ``exclude_can``):
        (N,) for (N, 6), float for (6,). Negative means penetration (approximate depth)."""
        scenario = scenario or self.scenario
        if scenario is None:
            raise ValueError("distance_to_scene: no scenario given")
        q = np.asarray(q, float)
        d = self.distance_to_boxes(np.atleast_2d(q), scene_boxes(scenario, exclude_can))
        return float(d[0]) if q.ndim == 1 else d

    def distance_to_sphere(self, q, centers, radius: float):
        """Clearance (m) of the whole arm (base included) to spheres of ``radius``.

        q (N, 6) with centers (N, 3) (one per configuration) or (3,) (shared): (N,).
        q (6,) with centers (3,): float; with centers (M, 3): (M,), one arm pose against M
        spheres (e.g. every hand)."""
        q = np.asarray(q, float)
        c = np.asarray(centers, float)
        a, b, r = self.link_capsules(np.atleast_2d(q))
        if q.ndim == 1 and c.ndim == 2:
            d = segment_point_distance(a[0][None], b[0][None], c[:, None, :]) - r[None, :]
            return d.min(axis=1) - radius
        c = c[None, None, :] if c.ndim == 1 else c[:, None, :]
        d = (segment_point_distance(a, b, c) - r[None, :]).min(axis=1) - radius
        return float(d[0]) if q.ndim == 1 else d

    def self_distance(self, q):
        """Smallest clearance (m) between non-adjacent capsules: (N,) or float."""
        q = np.asarray(q, float)
        a, b, r = self.link_capsules(np.atleast_2d(q))
        i, j = self._self_pairs[:, 0], self._self_pairs[:, 1]
        d = segment_segment_distance(a[:, i], b[:, i], a[:, j], b[:, j]) - r[i] - r[j]
        d = d.min(axis=1)
        return float(d[0]) if q.ndim == 1 else d

    def clearance(self, q, scenario: Scenario | None = None, boxes=None,
                  exact_below=np.inf):
        """min(scene clearance - d_obs, self clearance - SELF_MARGIN): >= 0 means valid.
        A lower bound above ``exact_below`` (the roadmap passes a small value: only the sign
        and small margins matter there)."""
        scenario = scenario or self.scenario
        if boxes is None:
            boxes = scene_boxes(scenario)
        q = np.atleast_2d(np.asarray(q, float))
        ds = self.distance_to_boxes(q, boxes, exact_below + scenario.distances.d_obs) - \
            scenario.distances.d_obs
        dself = self.self_distance(q) - SELF_MARGIN
        return np.minimum(ds, dself)

    def is_valid(self, q, scenario: Scenario | None = None):
        """In limits, clear of the scene by d_obs and of itself by SELF_MARGIN."""
        q = np.asarray(q, float)
        ok = (self.clearance(np.atleast_2d(q), scenario) >= 0) & self.within_limits(
            np.atleast_2d(q))
        return bool(ok[0]) if q.ndim == 1 else ok

    # ------------------------------------------------------------------ IK

    def grasp_target(self, can: Can, approach: str = "top", yaw: float | None = None):
        """TCP position and tool z axis (world) for grasping ``can``.

        top: TCP GRASP_STANDOFF above the top centre, tool pointing down. side: TCP beside
        the can, 0.01 m outside its wall and 0.02 m below its rim, tool pointing horizontally
        at the can axis from the robot's side. Both are within D_g of ``can_grasp_point``.
        """
        g = can_grasp_point(can)
        if approach == "top":
            return g + np.array([0.0, 0.0, GRASP_STANDOFF]), np.array([0.0, 0.0, -1.0])
        if approach == "side":
            v = np.asarray(can.position[:2], float) - self.base_position[:2]
            if yaw is not None:
                v = np.array([math.cos(yaw), math.sin(yaw)])
            v = v / max(np.linalg.norm(v), 1e-9)
            p = g.copy()
            p[:2] -= v * (can.radius + 0.01)
            p[2] -= 0.02
            return p, np.array([v[0], v[1], 0.0])
        raise ValueError(f"approach: expected 'top' or 'side', got {approach!r}")

    def _seeds(self, target_p, approach, seed, rng, n_random):
        pb = np.linalg.solve(self.base_T, np.append(target_p, 1.0))[:3]
        # the DH arm stretches along -x of the base at pan 0
        pan = math.atan2(-pb[1], -pb[0])
        seeds = []
        if seed is not None:
            seeds.append(np.asarray(seed, float).reshape(6))
        if approach == "top":
            for lift, elbow in ((-1.9, 1.9), (-1.3, 1.7), (-0.8, 1.2), (-2.2, 1.3)):
                seeds.append(np.array([pan, lift, elbow, -math.pi / 2 - (lift + elbow) + 0.0,
                                       -math.pi / 2, 0.0]))
        else:
            for lift, elbow in ((-1.6, 2.0), (-1.0, 1.8), (-0.6, 1.2)):
                seeds.append(np.array([pan, lift, elbow, -(lift + elbow), -math.pi / 2, 0.0]))
        for _ in range(n_random):
            seeds.append(rng.uniform(self.joint_lower, self.joint_upper))
        return [np.clip(s, self.joint_lower, self.joint_upper) for s in seeds]

    def ik(self, target_p, target_z, seed, iters: int = 150, damping: float = 0.05,
           tol_p: float = 1e-4, tol_ang: float = 1e-3):
        """Damped least squares on TCP position and tool axis (rotation about the tool axis is
        free). Returns (q, converged)."""
        pin, model, data, fid = self._pinocchio()
        Rb = self.base_T[:3, :3]
        pt = Rb.T @ (np.asarray(target_p, float) - self.base_T[:3, 3])
        zt = Rb.T @ np.asarray(target_z, float)
        zt = zt / np.linalg.norm(zt)
        q = np.asarray(seed, float).copy()
        lam2 = damping ** 2
        for _ in range(iters):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            M = data.oMf[fid]
            e_p = pt - M.translation
            z = M.rotation[:, 2]
            e_r = np.cross(z, zt)
            cosang = float(np.dot(z, zt))
            if cosang < 0:      # pointing the wrong way: rotate about any perpendicular
                e_r = e_r + np.cross(z, np.array([1.0, 0, 0]) if abs(z[0]) < 0.9
                                     else np.array([0, 1.0, 0]))
            if np.linalg.norm(e_p) < tol_p and cosang > math.cos(tol_ang):
                return q, True
            J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            err = np.concatenate([e_p, 0.5 * e_r])
            dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), err)
            step = np.max(np.abs(dq))
            if step > 0.3:
                dq *= 0.3 / step
            q = q + dq
            # wrap into the limits where a 2 pi shift helps, then clamp
            q = np.where(q > self.joint_upper, q - 2 * math.pi, q)
            q = np.where(q < self.joint_lower, q + 2 * math.pi, q)
            q = np.clip(q, self.joint_lower, self.joint_upper)
        return q, False

    def ik_grasp(self, can: Can, approach: str = "top", seed=None, scenario=None,
                 restarts: int = 30):
        """A grasp configuration for ``can`` (TCP at ``grasp_target``), within the joint
        limits and, when a scenario is known, clear of the scene by d_obs and of itself.

        Deterministic: fixed seeds (``seed`` first, then elbow-up poses aimed at the can, then
        ``restarts`` random ones from a generator keyed on the can id). Among the valid
        solutions of the first few seeds the one nearest ``home`` is returned. A side grasp
        tries approach directions from the robot's side first, then turned by up to 90 deg
        (a can behind another is taken from the side).
        """
        scenario = scenario or self.scenario
        if approach == "side":
            v = np.asarray(can.position[:2], float) - self.base_position[:2]
            yaw0 = math.atan2(v[1], v[0])
            yaws = [yaw0 + d for d in (0.0, 0.6, -0.6, 1.2, -1.2, 1.57, -1.57)]
        elif approach == "top":
            yaws = [None]
        else:
            raise ValueError(f"approach: expected 'top' or 'side', got {approach!r}")
        key = int.from_bytes(hashlib.sha256(can.id.encode()).digest()[:4], "little")
        reasons = set()
        for yaw in yaws:
            target_p, target_z = self.grasp_target(can, approach, yaw)
            rng = np.random.default_rng(key)
            best = None
            for i, s in enumerate(self._seeds(target_p, approach, seed, rng, restarts)):
                q, ok = self.ik(target_p, target_z, s)
                if not ok:
                    reasons.add("no IK convergence")
                    continue
                if not self.within_limits(q):
                    reasons.add("joint limits")
                    continue
                if scenario is not None and not self.is_valid(q, scenario):
                    reasons.add("collision")
                    continue
                cost = float(np.linalg.norm(q - self.home))
                if best is None or cost < best[0]:
                    best = (cost, q)
                if i >= 3:
                    break
            if best is not None:
                return best[1]
        raise UnreachableError(
            f"can {can.id!r}: no valid {approach} grasp near {np.round(target_p, 3).tolist()} "
            f"after {restarts} restarts per approach "
            f"({', '.join(sorted(reasons)) or 'no seeds'})")
