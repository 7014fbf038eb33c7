"""A synthetic bag with known answers, written without DDS (rosbags serializes the messages).

The episode (default scenario, one human), times in ms from the bag's start:
- /scene at 0: cans can_1..can_3; /joint_states at 100 Hz for 3 s, the arm at home, moving
  (joint velocity 0.5 rad/s) in [1000, 1500); /human/hand at 50 Hz, far from the arm except
  in [1200, 1400) where it is NEAR the TCP (so min separation = the clearance there and one
  violation recomputed from joints);
- /safety/events: one separation violation (arm, human), one contact (arm, human), one
  contact (arm:wrist_3_link, table);
- /planner/status every 100 ms (30): planning time 0.01 * (k + 1) s, "brake" for k in 5..7,
  target can_2 for k < 15, then can_1;
- /task_status: human takes can_2 at 1050 (the planner's target then: a conflict), robot can_1
  at 2000, human can_3 at 2550 with elapsed_s 2.5 and done;
- /human/true_goal: REACH can_2 at 100, CARRY at 1050, REACH can_3 at 1500, IDLE at 2550;
- /human/goal_belief every 50 ms from 100 to 2600: most likely can_1 until 450, can_2 from
  500 to 1450, can_3 from 1500 on. So 19 belief samples in reach 1 (8 wrong), 21 in reach 2
  (all right): accuracy 32/40 = 0.8, settle times 0.4 s and 0.0 s.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hrc_bag.bag import BagWriter, QosInfo, TypeRegistry

T0 = 1_700_000_000_000_000_000
NEAR_OFFSET = np.array([0.0, 0.0, 0.1])
FAR_HAND = (1.3, 0.0, 0.9)
ANSWERS = {
    "done": 1, "completion_time_mean_s": 2.5, "contacts": 1, "separation_violations": 1,
    "brakes_mean": 3.0, "conflicts_mean": 1.0, "cans_by_agent_mean": {"human": 2.0, "robot": 1.0},
    "decision_time_p50_s": float(np.percentile(0.01 * np.arange(1, 31), 50)),
    "decision_time_p99_s": float(np.percentile(0.01 * np.arange(1, 31), 99)),
    "belief_accuracy": 0.8,
}
SETTLE = [0.4, 0.0]


def _default(store, ftype):
    kind, detail = ftype
    kind = int(kind)
    if kind == 1:
        t = detail[0]
        return "" if t == "string" else False if t == "bool" else 0.0 if t.startswith("float") else 0
    if kind == 2:
        return mk(store, detail)
    if kind == 3:
        inner, n = detail
        if int(inner[0]) == 1 and inner[1][0] not in ("string", "bool"):
            return np.zeros(n, dtype=_dtype(inner[1][0]))
        return [_default(store, inner) for _ in range(n)]
    inner, _ = detail
    if int(inner[0]) == 1 and inner[1][0] not in ("string", "bool"):
        return np.zeros(0, dtype=_dtype(inner[1][0]))
    return []


def _dtype(t):
    return {"float64": np.float64, "float32": np.float32, "double": np.float64, "float": np.float32,
            "uint8": np.uint8, "int8": np.int8, "octet": np.uint8, "char": np.uint8,
            "uint16": np.uint16, "int16": np.int16, "uint32": np.uint32, "int32": np.int32,
            "uint64": np.uint64, "int64": np.int64}.get(t, np.float64)


def mk(store, typename, **kw):
    """A rosbags message object of `typename`, missing fields at their defaults."""
    _, fields = store.fielddefs[typename]
    vals = {}
    for name, ftype in fields:
        if name in kw:
            v = kw[name]
            kind, detail = ftype
            if int(kind) in (3, 4) and int(detail[0][0]) == 1 and detail[0][1][0] not in ("string", "bool"):
                v = np.asarray(v, dtype=_dtype(detail[0][1][0]))
            vals[name] = v
        else:
            vals[name] = _default(store, ftype)
    return store.types[typename](**vals)


class SynthBag:
    def __init__(self, path: Path, chunk_size: int = 64 * 1024):
        self.reg = TypeRegistry()
        self.w = BagWriter(path, self.reg, chunk_size=chunk_size)
        self.store = self.reg.store
        for t in ("hrc_msgs/msg/Scene", "sensor_msgs/msg/JointState", "geometry_msgs/msg/PointStamped",
                  "hrc_msgs/msg/SafetyEvent", "hrc_msgs/msg/PlannerStatus", "hrc_msgs/msg/TaskStatus",
                  "hrc_msgs/msg/HumanGoal", "hrc_msgs/msg/GoalBelief", "diagnostic_msgs/msg/DiagnosticArray"):
            self.reg.definition(t)

    def header(self, ms):
        t = T0 + ms * 1_000_000
        return mk(self.store, "std_msgs/msg/Header", frame_id="world",
                  stamp=mk(self.store, "builtin_interfaces/msg/Time", sec=t // 10**9, nanosec=t % 10**9))

    def put(self, topic, typename, ms, qos=None, **fields):
        self.reg.definition(typename)
        if topic not in self.w.topics:
            self.w.add_topic(topic, typename, [qos or QosInfo()])
        if "header" in [f for f, _ in self.store.fielddefs[typename][1]] and "header" not in fields:
            fields["header"] = self.header(ms)
        msg = mk(self.store, typename, **fields)
        self.w.write(topic, self.store.serialize_cdr(msg, typename), T0 + ms * 1_000_000)


# The world's /diagnostics (ms, remaining cans, its running minimum separation), if asked for:
# the episode ends at 2550 ms, and the later, smaller minimum is after the episode.
WORLD_DIAGNOSTICS = [(500, 2, 0.31), (1500, 2, 0.12), (2550, 0, 0.0987), (2900, 0, 0.01)]
# ... with the human node's, whose last says what the robot cost the person:
PERSON_COSTS = {"lost_s": "0.42", "waited_s": "0.3", "slowed_s": "0.5", "rechosen": "1",
                "avoided": "2"}


def write_synthetic_bag(path: Path, topics: set[str] | None = None, chunk_size: int = 64 * 1024,
                        world_diagnostics: bool = False) -> dict:
    """Write the episode above; only `topics` if given. Returns facts the test needs."""
    from hrc_prm.robot import JOINT_NAMES, RobotModel
    from hrc_prm.scenario import load_scenario

    sc = load_scenario("default")
    robot = RobotModel.for_scenario(sc)
    home = np.asarray(robot.home, float)
    tcp = np.asarray(robot.fk_ee(home), float)
    near = tcp + NEAR_OFFSET
    b = SynthBag(path, chunk_size=chunk_size)
    S = b.store
    want = (lambda t: True) if topics is None else (lambda t: t in topics)

    latched = QosInfo(depth=1, durability=1)      # as the world and human publish them

    def put(topic, typename, ms, **f):
        if want(topic):
            b.put(topic, typename, ms,
                  qos=latched if topic in ("/scene", "/task_status", "/human/true_goal") else None, **f)

    P = lambda x, y, z: mk(S, "geometry_msgs/msg/Point", x=float(x), y=float(y), z=float(z))  # noqa: E731
    cans = {"can_1": (0.45, -0.25), "can_2": (0.45, 0.0), "can_3": (0.45, 0.25)}
    events = []   # (ms, topic, type, fields)
    events.append((0, "/scene", "hrc_msgs/msg/Scene", dict(
        scenario="default", human_ids=["human"],
        table_pose=mk(S, "geometry_msgs/msg/Pose", position=P(0.55, 0, 0.36)),
        table_size=mk(S, "geometry_msgs/msg/Vector3", x=0.8, y=1.2, z=0.72),
        objects=[mk(S, "hrc_msgs/msg/SceneObject", id=c, position=P(x, y, 0.72), radius=0.03,
                    height=0.12) for c, (x, y) in cans.items()])))
    for ms in range(0, 3000, 10):
        moving = 1000 <= ms < 1500
        events.append((ms, "/joint_states", "sensor_msgs/msg/JointState", dict(
            name=list(JOINT_NAMES), position=home.tolist(),
            velocity=[0.5 if moving else 0.0] + [0.0] * 5)))
    for ms in range(0, 3000, 20):
        p = near if 1200 <= ms < 1400 else FAR_HAND
        events.append((ms, "/human/hand", "geometry_msgs/msg/PointStamped", dict(point=P(*p))))
    events.append((1250, "/safety/events", "hrc_msgs/msg/SafetyEvent",
                   dict(kind=1, agent_a="arm", agent_b="human", distance=0.05)))
    events.append((1300, "/safety/events", "hrc_msgs/msg/SafetyEvent",
                   dict(kind=0, agent_a="arm", agent_b="human", distance=0.0)))
    events.append((1310, "/safety/events", "hrc_msgs/msg/SafetyEvent",
                   dict(kind=0, agent_a="arm:wrist_3_link", agent_b="table", distance=0.0)))
    for k in range(30):
        events.append((100 * k, "/planner/status", "hrc_msgs/msg/PlannerStatus", dict(
            algorithm="despot", action="brake" if 5 <= k <= 7 else "move_to_goal",
            target_id="can_2" if k < 15 else "can_1", planning_time_s=0.01 * (k + 1))))
    taken = [(1050, "can_2", "human"), (2000, "can_1", "robot"), (2550, "can_3", "human")]
    for ms in sorted({0, 1050, 2000, 2550} | set(range(0, 3000, 200))):
        tk = [(c, w) for t, c, w in taken if t <= ms]
        rem = [c for c in cans if c not in [c for c, _ in tk]]
        events.append((ms, "/task_status", "hrc_msgs/msg/TaskStatus", dict(
            remaining_ids=rem, taken_ids=[c for c, _ in tk], taken_by=[w for _, w in tk],
            total=3, elapsed_s=2.5 if not rem else ms * 1e-3, done=not rem)))
    for ms, goal, phase in [(100, "can_2", 0), (1050, "can_2", 2), (1500, "can_3", 0), (2550, "", 3)]:
        events.append((ms, "/human/true_goal", "hrc_msgs/msg/HumanGoal",
                       dict(human_id="human", goal_id=goal, phase=phase)))
    for ms in range(100, 2601, 50):
        best = "can_1" if ms < 500 else "can_2" if ms < 1500 else "can_3"
        probs = [0.8 if g == best else 0.1 for g in cans]
        events.append((ms, "/human/goal_belief", "hrc_msgs/msg/GoalBelief",
                       dict(human_id="human", goal_ids=list(cans), probabilities=probs)))
    for ms, remaining, min_sep in WORLD_DIAGNOSTICS if world_diagnostics else []:
        kv = [mk(S, "diagnostic_msgs/msg/KeyValue", key=k, value=v) for k, v in
              (("remaining", str(remaining)), ("min_separation_m", f"{min_sep:.4f}"))]
        other = mk(S, "diagnostic_msgs/msg/DiagnosticStatus", name="hrc_planner/planner",
                   values=[mk(S, "diagnostic_msgs/msg/KeyValue", key="min_separation_m", value="0.0")])
        world = mk(S, "diagnostic_msgs/msg/DiagnosticStatus", name="hrc_sim/world", values=kv)
        lost = PERSON_COSTS if ms == WORLD_DIAGNOSTICS[-1][0] else {"lost_s": "0.1"}
        person = mk(S, "diagnostic_msgs/msg/DiagnosticStatus", name="hrc_sim/human", values=[
            mk(S, "diagnostic_msgs/msg/KeyValue", key=f"human.{k}", value=v)
            for k, v in {"phase": "idle", **lost}.items()])
        events.append((ms, "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
                       dict(status=[other, world, person])))
    events.sort(key=lambda e: e[0])
    for ms, topic, typename, fields in events:
        put(topic, typename, ms, **fields)
    b.w.close()
    return {"near": near, "robot": robot, "scenario": sc, "home": home}
