"""hrc_eval's `play` node as a real process over DDS: every message of 3 topics at 500 Hz
reaches a subscriber in another process, in order, with the original timing; topic filter,
remapping, start offset, rate factor and /clock; a missing bag is a clear error."""
from __future__ import annotations

import signal

from geometry_msgs.msg import PointStamped
from hrc_msgs.msg import PlannerStatus
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from harness import RosGraph

RATE_HZ = 500
T0 = 1_800_000_000_000_000_000


def keep_all():
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def write_bag(path, seconds: float):
    from hrc_bag.bag import BagWriter

    n = int(seconds * RATE_HZ)
    with BagWriter(path) as w:
        for t, typ in (("/a", "sensor_msgs/msg/JointState"), ("/b", "geometry_msgs/msg/PointStamped"),
                       ("/c", "hrc_msgs/msg/PlannerStatus")):
            w.add_topic(t, typ)
        for i in range(n):
            ts = T0 + i * 1_000_000_000 // RATE_HZ
            w.write("/a", serialize_message(JointState(name=["j"], position=[float(i)])), ts)
            p = PointStamped()
            p.point.x = float(i)
            w.write("/b", serialize_message(p), ts + 1000)
            w.write("/c", serialize_message(PlannerStatus(trials=i)), ts + 2000)
    return n


def play(g: RosGraph, bag, *params, name="play"):
    argv = [g.exe("hrc_bag", "play"), str(bag), "--ros-args", "-p", "wait_for_subscribers:=1"]
    for p in params:
        argv += ["-p", p]
    return g.start(name, argv)


def test_replay_delivers_every_message_at_500_hz_on_3_topics(ros_graph: RosGraph, tmp_path):
    g = ros_graph
    n = write_bag(tmp_path / "bag", 1.0)
    cols = {"/a": g.collect("/a", JointState, keep_all()), "/b": g.collect("/b", PointStamped, keep_all()),
            "/c": g.collect("/c", PlannerStatus, keep_all())}
    proc = play(g, tmp_path / "bag")
    for c in cols.values():
        c.wait_for(count=n, timeout=30)
    proc.popen.wait(timeout=15)
    assert proc.popen.returncode == 0, proc.output()
    assert [m.position[0] for m in cols["/a"].messages] == [float(i) for i in range(n)]
    assert [m.point.x for m in cols["/b"].messages] == [float(i) for i in range(n)]
    assert [m.trials for m in cols["/c"].messages] == list(range(n))
    span = cols["/a"].stamps[-1] - cols["/a"].stamps[0]
    assert 0.8 < span < 2.0, span          # recorded span (n - 1) / 500 s, at rate 1
    assert f"published {3 * n} of {3 * n}" in proc.output()


def test_replay_filter_remap_offset_rate_and_clock(ros_graph: RosGraph, tmp_path):
    g = ros_graph
    n = write_bag(tmp_path / "bag", 1.0)
    got = g.collect("/replay/b", PointStamped, keep_all())
    other = g.collect("/a", JointState, keep_all())
    clock = g.collect("/clock", Clock, 100)
    proc = play(g, tmp_path / "bag", "topics:=/b", "remap:=/b:=/replay/b", "start_offset_s:=0.5",
                "rate:=4.0", "clock_hz:=50.0")
    proc.popen.wait(timeout=30)
    assert proc.popen.returncode == 0, proc.output()
    msgs = got.wait_for(count=n // 2, timeout=10)
    assert [m.point.x for m in msgs] == [float(i) for i in range(n // 2, n)]
    assert other.messages == []
    span = got.stamps[-1] - got.stamps[0]
    assert span < 0.45, span               # 0.5 s of the bag at rate 4: ~0.125 s
    ticks = clock.wait_for(count=1, timeout=5)
    t = ticks[0].clock.sec * 10**9 + ticks[0].clock.nanosec
    assert T0 + 400_000_000 <= t <= T0 + 1_100_000_000


def test_play_missing_bag_is_a_clear_error(ros_graph: RosGraph, tmp_path):
    g = ros_graph
    proc = g.start("play", [g.exe("hrc_bag", "play"), str(tmp_path / "nope")])
    proc.popen.wait(timeout=20)
    assert proc.popen.returncode == 2
    assert "does not exist" in proc.output()
