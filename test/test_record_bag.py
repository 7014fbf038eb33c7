"""hrc_eval's `record` node as a real process over DDS: a scripted set of topics (standard
types, every hrc_msgs type, a best-effort publisher, a transient-local topic published before
the recorder starts) is recorded exactly and reads back with rosbags and mcap-ros2-support;
SIGTERM leaves a complete file; a SIGKILLed recorder leaves a truncated but readable bag."""
from __future__ import annotations

import json
import signal
from pathlib import Path

from geometry_msgs.msg import PointStamped
from hrc_msgs.msg import (GoalBelief, HumanGoal, PlannerStatus, SafetyEvent, Scene, SceneObject,
                          TaskStatus)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from bagtools import paced, wait_for_counts, wait_for_recording
from harness import RosGraph, reliable

N = 20


def best_effort(depth=50):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def make(i: int) -> dict:
    """The i-th message of every recorded topic (values chosen so every field is checkable)."""
    js = JointState(name=[f"j{k}" for k in range(6)], position=[i + 0.1 * k for k in range(6)],
                    velocity=[-float(i)] * 6)
    js.header.stamp.sec, js.header.stamp.nanosec, js.header.frame_id = 100 + i, 7 * i, "base"
    hand = PointStamped()
    hand.header.frame_id = "world"
    hand.point.x, hand.point.y, hand.point.z = 0.5 + i, -0.25, 0.8 + 1e-3 * i
    ma = MarkerArray(markers=[Marker(ns="n", id=i, type=Marker.SPHERE),
                              Marker(ns="m", id=-i, action=Marker.DELETEALL)])
    gb = GoalBelief(human_id="human", goal_ids=["can_1", "can_2"],
                    probabilities=[i / N, 1 - i / N], points_in_reach=i, stale=bool(i % 2))
    gb.reach_start.sec = i
    hg = HumanGoal(human_id="human", goal_id=f"can_{i}", phase=i % 4)
    ps = PlannerStatus(algorithm="despot", action="brake" if i % 3 == 0 else "move_to_goal",
                       target_id=f"can_{i % 6}", target_node=-i, planning_time_s=0.07 + 1e-4 * i,
                       trials=i, scenarios=48, tree_nodes=10 * i, tree_depth=i % 7,
                       root_lower=-1.5 * i, root_upper=2.5 * i, reason="stale hand" if i == 3 else "")
    se = SafetyEvent(kind=i % 7, agent_a="arm", agent_b="human", distance=0.01 * i, detail=f"e{i}")
    ts = TaskStatus(remaining_ids=[f"can_{k}" for k in range(i % 6)], taken_ids=["can_9"],
                    taken_by=["robot"], total=6, elapsed_s=0.5 * i, done=i == N - 1)
    so = SceneObject(id=f"can_{i}", radius=0.03, height=0.12)
    so.position.x = float(i)
    return {"/joint_states": js, "/human/hand": hand, "/markers": ma, "/human/goal_belief": gb,
            "/human/true_goal": hg, "/planner/status": ps, "/safety/events": se,
            "/task_status": ts, "/scene_object": so}


TYPES = {"/joint_states": JointState, "/human/hand": PointStamped, "/markers": MarkerArray,
         "/human/goal_belief": GoalBelief, "/human/true_goal": HumanGoal,
         "/planner/status": PlannerStatus, "/safety/events": SafetyEvent,
         "/task_status": TaskStatus, "/scene_object": SceneObject}


def latched_scene() -> Scene:
    s = Scene(scenario="recorded-before-start", human_ids=["human"])
    s.table_size.x, s.table_size.y, s.table_size.z = 0.8, 1.2, 0.72
    o = SceneObject(id="can_3", radius=0.03, height=0.12)
    o.position.x, o.position.y, o.position.z = 0.4, -0.2, 0.72
    s.objects.append(o)
    return s


def start_recorder(g: RosGraph, out: Path, topics, flush=0.2, name="record"):
    return g.start(name, [g.exe("hrc_bag", "record"), "--ros-args",
                          "-p", f"output:={out}", "-p", f"topics:={','.join(topics)}",
                          "-p", f"flush_period_s:={flush}", "-p", "discovery_period_s:=0.2"])


def test_record_every_type_exactly_and_read_back(ros_graph: RosGraph, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    g = ros_graph
    # A transient-local topic published before the recorder exists.
    scene_pub = g.publisher("/scene", Scene, reliable(1, transient_local=True))
    scene_pub.publish(latched_scene())
    pubs = {t: g.publisher(t, cls, best_effort() if t == "/human/hand" else reliable(50))
            for t, cls in TYPES.items()}
    bag = tmp_path / "bag"
    topics = list(TYPES) + ["/scene"]
    rec = start_recorder(g, bag, topics + ["/late"])
    wait_for_recording(g, topics, publishers=list(pubs.values()))
    sent = [make(i) for i in range(N)]
    for i in paced(N, 0.01):
        for t, msg in sent[i].items():
            pubs[t].publish(msg)
    expected = {t: N for t in TYPES}
    expected["/scene"] = 1
    # a topic that appears after the recorder started is picked up (it is in the list)
    late = g.publisher("/late", SceneObject, reliable(10))
    g.wait_for_subscriber("/late", timeout=20)
    late.publish(SceneObject(id="late"))
    expected["/late"] = 1
    wait_for_counts(g, bag, expected)
    rec.signal_group(signal.SIGTERM)          # SIGTERM: the file must be finished
    rec.popen.wait(timeout=15)
    assert rec.popen.returncode == 0, rec.output()
    assert "wrote" in rec.output()

    # --- rosbags: the rosbag2 directory (metadata.yaml + mcap) ---------------------------
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as r:
        conns = {c.topic: c for c in r.connections}
        assert set(conns) == set(topics) | {"/late"}
        counts = {t: c.msgcount for t, c in conns.items()}
        assert counts == expected, counts
        got: dict[str, list] = {}
        for c, _t, raw in r.messages():
            got.setdefault(c.topic, []).append(r.deserialize(raw, c.msgtype))
        assert conns["/human/hand"].ext.offered_qos_profiles[0].reliability.name == "BEST_EFFORT"
        assert conns["/scene"].ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
    assert got["/scene"][0].scenario == "recorded-before-start"
    assert got["/late"][0].id == "late"
    assert got["/scene"][0].objects[0].id == "can_3"
    for i in range(N):
        js = got["/joint_states"][i]
        assert list(js.name) == sent[i]["/joint_states"].name
        assert list(js.position) == list(sent[i]["/joint_states"].position)
        assert (js.header.stamp.sec, js.header.stamp.nanosec, js.header.frame_id) == (100 + i, 7 * i, "base")
        assert got["/human/hand"][i].point.x == 0.5 + i
        assert got["/human/hand"][i].point.z == 0.8 + 1e-3 * i
        assert [m.id for m in got["/markers"][i].markers] == [i, -i]
        gb = got["/human/goal_belief"][i]
        assert list(gb.probabilities) == [i / N, 1 - i / N] and gb.points_in_reach == i
        assert gb.stale == bool(i % 2) and gb.reach_start.sec == i
        assert got["/human/true_goal"][i].goal_id == f"can_{i}" and got["/human/true_goal"][i].phase == i % 4
        ps, ps0 = got["/planner/status"][i], sent[i]["/planner/status"]
        for f in ("algorithm", "action", "target_id", "target_node", "planning_time_s", "trials",
                  "scenarios", "tree_nodes", "tree_depth", "root_lower", "root_upper", "reason"):
            assert getattr(ps, f) == getattr(ps0, f), f
        se = got["/safety/events"][i]
        assert (se.kind, se.distance, se.detail) == (i % 7, 0.01 * i, f"e{i}")
        ts = got["/task_status"][i]
        assert list(ts.remaining_ids) == [f"can_{k}" for k in range(i % 6)]
        assert ts.elapsed_s == 0.5 * i and ts.done == (i == N - 1)
        assert got["/scene_object"][i].position.x == float(i)

    # --- mcap-ros2-support on the .mcap file: profile, schemas, summary -----------------------
    mcap_file = next(bag.glob("*.mcap"))
    with open(mcap_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary.statistics.message_count == sum(expected.values())
        for ch in summary.channels.values():
            sc = summary.schemas[ch.schema_id]
            assert ch.message_encoding == "cdr" and sc.encoding == "ros2msg"
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
            assert "reliability:" in ch.metadata["offered_qos_profiles"]
            # the schema is the full definition: it parses, dependencies included
            parts = sc.data.decode().split("=" * 80 + "\n")
            types = get_types_from_msg(parts[0], sc.name)
            for dep in parts[1:]:
                head, _, body = dep.partition("\n")
                assert head.startswith("MSG: ")
                types.update(get_types_from_msg(body, head[5:]))
            store = get_typestore(Stores.EMPTY)
            store.register(types)
            assert store.hash_rihs01(sc.name) == ch.metadata["topic_type_hash"], sc.name
        decoded = {}
        for _s, ch, _m, msg in reader.iter_decoded_messages():
            decoded.setdefault(ch.topic, []).append(msg)
        assert [m.trials for m in decoded["/planner/status"]] == list(range(N))
        assert [m.goal_ids for m in decoded["/human/goal_belief"]][0] == ["can_1", "can_2"]
        assert any(m.name == "rosbag2" for m in reader.iter_metadata())
    stats = json.loads((bag / "record_stats.json").read_text())
    assert all(t["lost"] == 0 for t in stats["topics"].values())


def test_killed_recorder_leaves_a_truncated_readable_bag(ros_graph: RosGraph, tmp_path):
    from hrc_bag.bag import BagReader

    g = ros_graph
    pub = g.publisher("/joint_states", JointState, reliable(50))
    bag = tmp_path / "killed"
    rec = start_recorder(g, bag, ["/joint_states"], flush=0.1)
    wait_for_recording(g, ["/joint_states"], publishers=[pub])
    for i in paced(60, 0.005):
        pub.publish(make(i % N)["/joint_states"])
    wait_for_counts(g, bag, {"/joint_states": 60})
    rec.signal_group(signal.SIGKILL)
    rec.popen.wait(timeout=5)
    r = BagReader(bag)
    assert r.truncated
    assert len(list(r.select(["/joint_states"]))) == 60  # all flushed chunks are readable
    from hrc_eval.bag_eval import evaluate_bag
    ev = evaluate_bag(bag)                                # and evaluated, as far as it goes
    assert ev.truncated and any("truncated" in n for n in ev.messages)
    assert "/task_status" in ev.missing_topics
    assert ev.series["joint_q"].shape == (60, 6)


def test_every_executable_has_help():
    import subprocess
    from harness import INSTALL
    for pkg, exe in (("hrc_bag", "record"), ("hrc_bag", "play"), ("hrc_eval", "evaluate"),
                     ("hrc_eval", "replay_components")):
        out = subprocess.run([str(INSTALL / pkg / "lib" / pkg / exe), "--help"],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and "usage" in out.stdout.lower(), (exe, out.stderr)


def test_sigterm_while_messages_flow_leaves_a_complete_file(ros_graph: RosGraph, tmp_path):
    import threading

    from hrc_bag.bag import BagReader

    g = ros_graph
    pub = g.publisher("/joint_states", JointState, reliable(50))
    bag = tmp_path / "flowing"
    rec = start_recorder(g, bag, ["/joint_states"], flush=0.1)
    wait_for_recording(g, ["/joint_states"], publishers=[pub])
    stop = threading.Event()

    def spam():
        i = 0
        while not stop.is_set():
            pub.publish(make(i % N)["/joint_states"])
            i += 1
            stop.wait(0.002)
    th = threading.Thread(target=spam, daemon=True)
    th.start()
    try:
        wait_for_counts(g, bag, {"/joint_states": 100})
        rec.signal_group(signal.SIGTERM)             # while messages keep arriving
        rec.popen.wait(timeout=15)
    finally:
        stop.set()
        th.join(timeout=2)
    assert rec.popen.returncode == 0, rec.output()
    r = BagReader(bag)
    assert not r.truncated, r.errors                 # summary and footer written
    n = r.topics["/joint_states"].count
    stats = json.loads((bag / "record_stats.json").read_text())
    assert n >= 100 and stats["topics"]["/joint_states"]["messages"] == n
    from bagtools import metadata_counts
    assert metadata_counts(bag)["/joint_states"] == n
