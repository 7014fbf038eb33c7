"""Scenarios: the table, the cans, the robot base and the humans, loaded from YAML.

One file per scenario, shipped inside this package (``hrc_prm/scenarios/*.yaml``), so the
simulator, the planner and the tests all read the same scene. Loading validates every field
and rejects a bad file with a :class:`ScenarioError` whose message names the field
(``cans[3].position``), because a silently wrong scene makes every later figure wrong.

Frame ``world``: z up, origin on the floor below the robot base; +x points from the robot
across the table toward the human(s). Units are SI (m, rad).

Grasp point: a can counts as reached ("end effector within D_g of the can") when the robot's
tool centre point (TCP, see :mod:`hrc_prm.robot`) or a hand is within ``d_g`` of
:func:`can_grasp_point`, the centre of the can's *top* face. The top centre is chosen because
the default grasp approaches from above; a side grasp puts the TCP beside the can just below
its rim, which is also within ``d_g`` (see ``RobotModel.ik_grasp``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

__all__ = [
    "Can", "Table", "HumanSpec", "Distances", "Scenario", "ScenarioError",
    "load_scenario", "list_scenarios", "scenario_from_dict", "can_grasp_point",
    "scenario_digest", "scenario_path", "REACH_MIN", "REACH_MAX", "MIN_CAN_GAP",
]

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"

# Horizontal distance (m) from the robot base axis within which a can must stand. The UR5e
# reaches 0.85 m at the flange; with a 0.15 m tool pointing down at a can top, 0.75 m leaves
# room for IK without a fully stretched (singular) arm, and 0.3 m keeps the gripper clear of
# the base.
REACH_MIN = 0.30
REACH_MAX = 0.75
# Minimum free gap (m) between two can walls: below this a gripper cannot take one can
# without touching its neighbour.
MIN_CAN_GAP = 0.03

_ID_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


class ScenarioError(ValueError):
    """A scenario file or dict is invalid; the message starts with the offending field."""


@dataclass(frozen=True, eq=False)
class Can:
    """A vertical cylinder on the table. ``position`` is the centre of its base (world, m)."""

    id: str
    position: np.ndarray
    radius: float
    height: float


@dataclass(frozen=True, eq=False)
class Table:
    """Axis-aligned box. ``center`` is the box centre, ``size`` its full extents (m)."""

    center: np.ndarray
    size: np.ndarray

    @property
    def top_z(self) -> float:
        return float(self.center[2] + self.size[2] / 2.0)

    @property
    def lower(self) -> np.ndarray:
        return self.center - self.size / 2.0

    @property
    def upper(self) -> np.ndarray:
        return self.center + self.size / 2.0


@dataclass(frozen=True, eq=False)
class HumanSpec:
    """A simulated person: ``start`` is the hand's rest point, ``dropoff`` where cans go."""

    id: str
    start: np.ndarray
    dropoff: np.ndarray


@dataclass(frozen=True)
class Distances:
    """Task distances (m), the paper's D_g, D_obs, D_hum and D_far."""

    d_g: float
    d_obs: float
    d_hum: float
    d_far: float


@dataclass(frozen=True, eq=False)
class Scenario:
    name: str
    table: Table
    cans: tuple
    robot_base: np.ndarray
    robot_base_yaw: float
    humans: tuple
    distances: Distances
    hand_radius: float
    source: str
    description: str = ""

    @property
    def can_ids(self) -> tuple:
        return tuple(c.id for c in self.cans)

    def can(self, can_id: str) -> Can:
        for c in self.cans:
            if c.id == can_id:
                return c
        raise ScenarioError(f"can id {can_id!r}: unknown in scenario {self.name!r} "
                            f"(known: {', '.join(self.can_ids)})")

    def human(self, human_id: str) -> HumanSpec:
        for h in self.humans:
            if h.id == human_id:
                return h
        raise ScenarioError(f"human id {human_id!r}: unknown in scenario {self.name!r}")

    def to_dict(self) -> dict:
        """Plain-data form (lists and floats), the inverse of :func:`scenario_from_dict`."""
        return {
            "name": self.name,
            "description": self.description,
            "table": {"center": _fl(self.table.center), "size": _fl(self.table.size)},
            "robot_base": {"position": _fl(self.robot_base), "yaw": float(self.robot_base_yaw)},
            "cans": [{"id": c.id, "position": _fl(c.position), "radius": float(c.radius),
                      "height": float(c.height)} for c in self.cans],
            "humans": [{"id": h.id, "start": _fl(h.start), "dropoff": _fl(h.dropoff)}
                       for h in self.humans],
            "distances": {"d_g": self.distances.d_g, "d_obs": self.distances.d_obs,
                          "d_hum": self.distances.d_hum, "d_far": self.distances.d_far},
            "hand_radius": float(self.hand_radius),
        }


def _fl(a) -> list:
    return [float(x) for x in np.asarray(a).ravel()]


def can_grasp_point(can: Can) -> np.ndarray:
    """The point the grasp distance D_g is measured to: the centre of the can's top face."""
    p = np.array(can.position, dtype=float)
    p[2] += can.height
    return p


def scenario_digest(s: Scenario) -> str:
    """Stable SHA-256 of the scene content (not the file path or description): cache key."""
    d = s.to_dict()
    d.pop("description", None)
    blob = json.dumps(d, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()


def list_scenarios() -> list:
    """Names of the scenarios shipped with the package."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def scenario_path(name_or_path: str) -> Path:
    """Resolve a shipped scenario name or a file path to a path."""
    p = Path(os.path.expanduser(str(name_or_path)))
    if p.suffix in (".yaml", ".yml") or os.sep in str(name_or_path):
        if not p.is_file():
            raise ScenarioError(f"scenario: file not found: {p}")
        return p
    cand = SCENARIO_DIR / f"{name_or_path}.yaml"
    if not cand.is_file():
        raise ScenarioError(f"scenario: unknown name {name_or_path!r} "
                            f"(shipped: {', '.join(list_scenarios())}; or give a .yaml path)")
    return cand


def load_scenario(name_or_path: str) -> Scenario:
    """Load and validate a shipped scenario by name (``default``) or a YAML file by path."""
    if isinstance(name_or_path, Scenario):
        return name_or_path
    path = scenario_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ScenarioError(f"scenario: {path} is not valid YAML: {e}") from e
    return scenario_from_dict(data, source=str(path))


# --------------------------------------------------------------------------- validation


def _keys(d, field: str, required: set, optional: set = frozenset()) -> None:
    if not isinstance(d, dict):
        raise ScenarioError(f"{field}: expected a mapping, got {type(d).__name__}")
    missing = required - d.keys()
    if missing:
        raise ScenarioError(f"{field}.{sorted(missing)[0]}: missing")
    unknown = d.keys() - required - optional
    if unknown:
        raise ScenarioError(f"{field}.{sorted(map(str, unknown))[0]}: unknown field")


def _num(v, field: str, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{field}: expected a number, got {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise ScenarioError(f"{field}: must be finite, got {v!r}")
    if positive and x <= 0:
        raise ScenarioError(f"{field}: must be > 0, got {v!r}")
    if nonneg and x < 0:
        raise ScenarioError(f"{field}: must be >= 0, got {v!r}")
    return x


def _vec(v, field: str, n: int = 3, positive: bool = False) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ScenarioError(f"{field}: expected a list of {n} numbers, got {v!r}")
    return np.array([_num(x, f"{field}[{i}]", positive=positive) for i, x in enumerate(v)])


def _ident(v, field: str) -> str:
    if not isinstance(v, str) or not _ID_RE.match(v):
        raise ScenarioError(f"{field}: expected an id of letters, digits and '_' "
                            f"starting with a letter, got {v!r}")
    return v


def _entries(raw, field: str, kind: str, keys: set):
    """(field name, entry, id) of each entry of a non-empty list of mappings with unique ids."""
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(f"{field}: expected a non-empty list")
    seen = set()
    for i, entry in enumerate(raw):
        f = f"{field}[{i}]"
        _keys(entry, f, keys)
        eid = _ident(entry["id"], f"{f}.id")
        if eid in seen:
            raise ScenarioError(f"{f}.id: duplicate {kind} id {eid!r}")
        seen.add(eid)
        yield f, entry, eid


def scenario_from_dict(data, source: str = "<dict>") -> Scenario:
    """Validate a plain dict (as loaded from YAML) and build a :class:`Scenario`."""
    _keys(data, "scenario", {"name", "table", "robot_base", "cans", "humans", "distances",
                             "hand_radius"}, {"description"})
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"name: expected a non-empty string, got {name!r}")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise ScenarioError("description: expected a string")

    _keys(data["table"], "table", {"center", "size"})
    table = Table(center=_vec(data["table"]["center"], "table.center"),
                  size=_vec(data["table"]["size"], "table.size", positive=True))
    top = table.top_z

    _keys(data["robot_base"], "robot_base", {"position", "yaw"})
    base = _vec(data["robot_base"]["position"], "robot_base.position")
    yaw = _num(data["robot_base"]["yaw"], "robot_base.yaw")
    lo, hi = table.lower, table.upper
    if not (lo[0] <= base[0] <= hi[0] and lo[1] <= base[1] <= hi[1]
            and abs(base[2] - top) < 1e-6):
        raise ScenarioError(f"robot_base.position: {base.tolist()} must stand on the table "
                            f"top (z = {top:g}, inside its footprint)")

    dd = data["distances"]
    _keys(dd, "distances", {"d_g", "d_obs", "d_hum", "d_far"})
    dist = Distances(**{k: _num(dd[k], f"distances.{k}", positive=True)
                        for k in ("d_g", "d_obs", "d_hum", "d_far")})
    if dist.d_far < dist.d_hum:
        raise ScenarioError(f"distances.d_far: must be >= d_hum ({dist.d_hum:g}), "
                            f"got {dist.d_far:g}")
    hand_radius = _num(data["hand_radius"], "hand_radius", positive=True)

    cans = []
    for f, c, cid in _entries(data["cans"], "cans", "can", {"id", "position", "radius", "height"}):
        pos_raw = c["position"]
        if isinstance(pos_raw, (list, tuple)) and len(pos_raw) == 2:
            pos = np.append(_vec(pos_raw, f"{f}.position", n=2), top)
        else:
            pos = _vec(pos_raw, f"{f}.position")
            if abs(pos[2] - top) > 1e-6:
                raise ScenarioError(f"{f}.position: z = {pos[2]:g} is not on the table top "
                                    f"(z = {top:g}); give [x, y] or the top's z")
        r = _num(c["radius"], f"{f}.radius", positive=True)
        h = _num(c["height"], f"{f}.height", positive=True)
        if not (lo[0] + r <= pos[0] <= hi[0] - r and lo[1] + r <= pos[1] <= hi[1] - r):
            raise ScenarioError(f"{f}.position: {pos[:2].tolist()} is not on the table "
                                f"footprint x [{lo[0]:g}, {hi[0]:g}], y [{lo[1]:g}, {hi[1]:g}]")
        reach = float(np.hypot(*(pos[:2] - base[:2])))
        if not (REACH_MIN <= reach <= REACH_MAX):
            raise ScenarioError(f"{f}.position: can {cid!r} is {reach:.3f} m from the robot "
                                f"base, out of reach [{REACH_MIN}, {REACH_MAX}] m")
        cans.append(Can(id=cid, position=pos, radius=r, height=h))
    for i in range(len(cans)):
        for j in range(i):
            a, b = cans[i], cans[j]
            gap = float(np.hypot(*(a.position[:2] - b.position[:2]))) - a.radius - b.radius
            if gap < MIN_CAN_GAP:
                raise ScenarioError(f"cans[{i}].position: can {a.id!r} overlaps can {b.id!r} "
                                    f"(wall gap {gap:.3f} m < {MIN_CAN_GAP} m)")

    humans = []
    for f, h, hid in _entries(data["humans"], "humans", "human", {"id", "start", "dropoff"}):
        pts = {}
        for key in ("start", "dropoff"):
            p = _vec(h[key], f"{f}.{key}")
            if lo[0] <= p[0] <= hi[0] and lo[1] <= p[1] <= hi[1]:
                raise ScenarioError(f"{f}.{key}: {p.tolist()} is inside the table footprint; "
                                    "the human stands outside it")
            if p[2] <= top:
                raise ScenarioError(f"{f}.{key}: z = {p[2]:g} must be above the table top")
            pts[key] = p
        humans.append(HumanSpec(id=hid, start=pts["start"], dropoff=pts["dropoff"]))

    return Scenario(name=name, table=table, cans=tuple(cans), robot_base=base,
                    robot_base_yaw=yaw, humans=tuple(humans), distances=dist,
                    hand_radius=hand_radius, source=source, description=desc)
