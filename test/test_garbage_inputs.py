"""Garbage on every input topic of the whole stack for 10 s, from a separate process: nothing
crashes, every node counts what it rejected on /diagnostics, and the arm never moves unsafely
(joint and speed limits, no contact). Plus the human node's pure /scene check.

Run as a script, this file is the garbage publisher:
    python test/test_garbage_inputs.py --seconds 10 --rate 60 --seed 1
Every message it sends is wrong in at least one way that the receiving nodes must catch
(NaN/inf, huge values, wrong lengths, unknown or duplicate ids, wrong frames, random stamps):
a well-formed but harmful command is not garbage but an attack, which is for DDS security
(docs/SROS2.md).
"""
from __future__ import annotations

import argparse
import math
import random
import sys
import time

HUMAN = "human"
JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
          "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
CANS = [f"can_{i}" for i in range(6)]
BAD = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e9]


# -- the garbage publisher (a separate process) ----------------------------------------------
class Garbage:
    def __init__(self, seed: int, now: float):
        self.r = random.Random(seed)
        self.now = now

    def num(self):
        r = self.r
        return r.choice([r.choice(BAD), r.uniform(-10, 10), r.uniform(-1e6, 1e6), 0.0])

    def stamp(self, msg_stamp):
        r = self.r
        t = r.choice([self.now() + r.uniform(-1e4, 1e4), self.now() + r.uniform(-2, 2), 0.0,
                      r.uniform(0, 2 ** 31 - 1), self.now()])
        msg_stamp.sec = int(max(0, min(t, 2 ** 31 - 1)))
        msg_stamp.nanosec = r.randint(0, 999_999_999)

    def trajectory(self, JointTrajectory, JointTrajectoryPoint, Duration):
        r = self.r
        m = JointTrajectory()
        names = list(JOINTS)
        fault = r.choice(["nan", "length", "unknown", "missing", "duplicate", "limits", "times",
                          "empty", "velocities"])
        if fault == "unknown":
            names[r.randrange(6)] = r.choice(["", "joint_x", "elbow", "\u00e9"])
        elif fault == "missing":
            names.pop(r.randrange(6))
        elif fault == "duplicate":
            names[r.randrange(1, 6)] = names[0]
        r.shuffle(names)
        m.joint_names = names
        self.stamp(m.header.stamp)
        n_pts = 0 if fault == "empty" else r.randint(1, 6)
        t = 0.0
        for k in range(n_pts):
            pt = JointTrajectoryPoint()
            n = len(names) + (r.choice([-3, -1, 1, 5]) if fault == "length" else 0)
            pt.positions = [r.uniform(-0.5, 0.5) for _ in range(max(n, 0))]
            if fault == "nan" and pt.positions:
                pt.positions[r.randrange(len(pt.positions))] = r.choice(BAD[:3])
            if fault == "limits" and pt.positions:
                pt.positions[r.randrange(len(pt.positions))] = r.choice([100.0, -50.0, 1e308])
            if fault == "velocities":
                pt.velocities = r.choice([[math.nan] * len(names), [0.0] * (len(names) + 2)])
            t = (t - r.uniform(0, 1)) if fault == "times" and k > 0 else t + r.uniform(0.01, 2)
            t = max(t, 0.0)
            pt.time_from_start = Duration(sec=int(t), nanosec=int((t % 1) * 1e9))
            m.points.append(pt)
        if fault == "times" and len(m.points) < 2:      # make the times fault real
            pt = JointTrajectoryPoint()
            pt.positions = list(m.points[0].positions)
            pt.time_from_start = m.points[0].time_from_start
            m.points.append(pt)
        return m

    def hand(self, PointStamped):
        r = self.r
        m = PointStamped()
        self.stamp(m.header.stamp)
        fault = r.choice(["nan", "far", "frame"])
        p = [r.uniform(0.0, 1.5), r.uniform(-0.8, 0.8), r.uniform(0.7, 1.4)]
        m.header.frame_id = "world"
        if fault == "nan":
            p[r.randrange(3)] = r.choice(BAD[:3])
        elif fault == "far":              # finite, harmless far away, outside any workspace
            p[r.randrange(3)] = r.choice([1e3, -1e4, 1e308, 5e6])
        else:
            m.header.frame_id = r.choice(["map", "base_link", "x" * 300, "wörld"])
        m.point.x, m.point.y, m.point.z = p
        return m

    def belief(self, GoalBelief):
        r = self.r
        m = GoalBelief()
        self.stamp(m.header.stamp)
        m.header.frame_id = r.choice(["world", "", "map"])
        m.human_id = r.choice([HUMAN, "", "intruder"])
        ids = r.sample(CANS, r.randint(1, 6))
        probs = [r.random() for _ in ids]
        s = sum(probs)
        probs = [p / s for p in probs]
        fault = r.choice(["length", "unknown", "nan", "negative", "sum", "duplicate"])
        if fault == "length":
            probs = probs + [0.0] * r.randint(1, 4) if r.random() < 0.5 else probs[:-1]
        elif fault == "unknown":
            ids[r.randrange(len(ids))] = r.choice(["can_99", "", "table", "can_-1"])
        elif fault == "nan":
            probs[r.randrange(len(probs))] = r.choice(BAD[:3])
        elif fault == "negative":
            probs[0] = -abs(probs[0]) - 0.1
        elif fault == "sum":
            probs = [p * r.choice([0.0, 2.0, 1e6]) + 0.01 for p in probs]
        else:
            ids = ids + [ids[0]]
            probs = probs + [0.0]
        m.goal_ids, m.probabilities = ids, probs
        m.points_in_reach = r.randint(0, 2 ** 32 - 1)
        m.stale = r.random() < 0.5
        return m

    def scene(self, Scene, SceneObject):
        r = self.r
        m = Scene()
        self.stamp(m.header.stamp)
        m.header.frame_id = r.choice(["world", "", "map"])
        m.scenario = r.choice(["default", "", "cans24", "nonsense"])
        m.table_pose.position.x = r.choice([0.55, math.nan, 1e308])
        m.table_size.x, m.table_size.y, m.table_size.z = (r.choice([0.8, -1.0, math.inf, 0.0])
                                                           for _ in range(3))
        n = r.randint(1, 12)
        for k in range(n):
            # every object is bad for every reader: NaN/inf somewhere, or an empty id
            o = SceneObject(id=r.choice(CANS + ["", "can_99", "x" * 100]),
                            radius=r.choice([0.03, math.nan, -1.0]),
                            height=r.choice([0.12, math.inf, -5.0]))
            o.position.x, o.position.y, o.position.z = (self.num() for _ in range(3))
            if o.id and all(math.isfinite(v) for v in (o.position.x, o.position.y,
                                                       o.position.z, o.height)):
                o.position.z = math.nan
            m.objects.append(o)
        m.human_ids = [r.choice([HUMAN, "", "a/b", "human_9"]) for _ in range(r.randint(0, 3))]
        return m

    def task_status(self, TaskStatus):
        r = self.r
        m = TaskStatus()
        self.stamp(m.header.stamp)
        m.remaining_ids = [r.choice(CANS + ["", "?"]) for _ in range(r.randint(0, 8))]
        m.taken_ids = [r.choice(CANS) for _ in range(r.randint(0, 8))]
        m.taken_by = [r.choice(["robot", HUMAN, ""]) for _ in range(r.randint(0, 3))]
        m.total = r.randint(0, 2 ** 32 - 1)
        m.elapsed_s = self.num()
        m.done = r.random() < 0.5
        return m


def garbage_main(argv) -> int:
    ap = argparse.ArgumentParser(description="publish garbage on every hrc input topic")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=60.0, help="messages per second per topic")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)

    import rclpy
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import PointStamped
    from hrc_msgs.msg import GoalBelief, Scene, SceneObject, TaskStatus
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    def qos(latched=False):
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1 if latched else 10,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                          else DurabilityPolicy.VOLATILE)

    rclpy.init(args=[])
    node = rclpy.create_node("garbage")
    g = Garbage(a.seed, lambda: time.time())
    pubs = [
        (node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", qos()),
         lambda: g.trajectory(JointTrajectory, JointTrajectoryPoint, Duration)),
        (node.create_publisher(PointStamped, f"/{HUMAN}/hand", qos()), lambda: g.hand(PointStamped)),
        (node.create_publisher(GoalBelief, f"/{HUMAN}/goal_belief", qos()),
         lambda: g.belief(GoalBelief)),
        (node.create_publisher(Scene, "/scene", qos(latched=True)),
         lambda: g.scene(Scene, SceneObject)),
        (node.create_publisher(TaskStatus, "/task_status", qos(latched=True)),
         lambda: g.task_status(TaskStatus)),
    ]
    # wait (bounded) until every topic has its readers, then send for `seconds`
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p, _ in pubs[:4]):
        rclpy.spin_once(node, timeout_sec=0.05)
    print("garbage: readers " + ", ".join(f"{p.topic_name}={p.get_subscription_count()}"
                                          for p, _ in pubs), flush=True)
    sent = 0
    t0 = time.monotonic()
    period = 1.0 / a.rate
    while time.monotonic() - t0 < a.seconds:
        for pub, make in pubs:
            pub.publish(make())
            sent += 1
        time.sleep(max(0.0, t0 + period * (sent // len(pubs)) - time.monotonic()))
    print(f"garbage: sent {sent} messages in {time.monotonic() - t0:.1f} s", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(garbage_main(sys.argv[1:]))


# -- the tests ---------------------------------------------------------------------------------
import numpy as np  # noqa: E402


def diag_of(msgs, name):
    for m in reversed(msgs):
        for st in m.status:
            if st.name == name:
                return {kv.key: kv.value for kv in st.values}
    return {}


def rejected(values: dict, prefix: str) -> int:
    return sum(int(v) for k, v in values.items() if k.startswith(prefix))


def test_garbage_on_every_input_for_10_s(ros_graph):
    from diagnostic_msgs.msg import DiagnosticArray
    from hrc_msgs.msg import SafetyEvent
    from sensor_msgs.msg import JointState

    from harness import reliable
    from hrc_prm.robot import RobotModel
    from hrc_prm.scenario import load_scenario
    from test_fault_injection import start_stack

    g = ros_graph
    robot = RobotModel.for_scenario(load_scenario("default"))
    joints = g.collect("/joint_states", JointState, qos=reliable(200))
    events = g.collect("/safety/events", SafetyEvent, qos=reliable(200))
    diags = g.collect("/diagnostics", DiagnosticArray, qos=reliable(200))
    procs = start_stack(g)
    joints.wait_for(count=10, timeout=30)
    garbage = g.start("garbage", [sys.executable, __file__, "--seconds", "10", "--rate", "60",
                                  "--seed", "3"])
    assert g.wait_until(lambda: not garbage.alive(), 60), "the garbage publisher hung"
    assert garbage.popen.returncode == 0, garbage.output()
    print(garbage.output())
    t_end = time.time()
    names = {"world": "hrc_sim/world", "human": "hrc_sim/human",
             "belief_tracker": f"belief_tracker: {HUMAN}", "planner": "hrc_planner/planner"}
    # every node counted what it rejected (diagnostics come at 1 Hz)
    diags.wait_for(lambda ms: all(diag_of([m for m in ms if m.header.stamp.sec >= t_end - 1], n)
                                  for n in names.values()), timeout=15)
    d = {k: diag_of(diags.messages, n) for k, n in names.items()}
    dead = {n: p.popen.returncode for n, p in procs.items() if not p.alive()}
    assert not dead, f"nodes died under garbage: {dead}"
    print({k: {kk: vv for kk, vv in v.items() if kk.startswith("rejected")} for k, v in d.items()})
    assert int(d["world"]["rejected_total"]) > 0
    assert rejected(d["human"], "rejected.scene.") > 0
    assert rejected(d["belief_tracker"], "rejected.hand.") > 0
    assert rejected(d["belief_tracker"], "rejected.scene.") > 0
    for source in ("hand", "goal_belief", "scene"):
        assert rejected(d["planner"], f"rejected.{source}.") > 0, (source, d["planner"])
    assert d["belief_tracker"].get("rejected.internal_error", "0") == "0"
    # the arm: within its joint and speed limits all along, no contact
    q = np.array([m.position for m in joints.messages])
    v = np.array([m.velocity for m in joints.messages])
    assert len(q) > 500 and np.all(np.isfinite(q)) and np.all(np.isfinite(v))
    assert np.all(q >= robot.joint_lower - 1e-6) and np.all(q <= robot.joint_upper + 1e-6)
    assert np.all(np.abs(v) <= robot.velocity_limits + 1e-6)
    contacts = [e for e in events.messages if e.kind == SafetyEvent.CONTACT]
    assert not contacts, [(e.agent_a, e.agent_b, e.detail) for e in contacts]


def test_human_scene_check():
    from hrc_sim.human_node import scene_reason
    cans = {"can_0": (0.4, -0.2, 0.72), "can_1": (0.4, 0.2, 0.72)}
    good = [("can_1", (0.4, 0.2, 0.72), 0.03, 0.12)]
    assert scene_reason(good, cans, "default", "default", "world") == (None, "")
    assert scene_reason([], cans)[0] is None
    cases = {
        "scenario": (good, dict(scenario="cans12", expected_scenario="default")),
        "wrong_frame": (good, dict(frame_id="map")),
        "duplicate_id": (good + good, {}),
        "non_finite": ([("can_0", (math.nan, 0, 0.72), 0.03, 0.12)], {}),
        "unknown_id": ([("can_9", (0.4, 0.2, 0.72), 0.03, 0.12)], {}),
        "position_mismatch": ([("can_0", (0.9, 0.2, 0.72), 0.03, 0.12)], {}),
    }
    for reason, (objs, kw) in cases.items():
        assert scene_reason(objs, cans, **kw)[0] == reason
