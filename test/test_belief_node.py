"""hrc_belief's belief_tracker as a real process over DDS: a scripted hand path gives the
expected belief; bad points are counted (on /diagnostics) and ignored; a silent hand gives
decaying stale beliefs; several humans; clean exit on SIGTERM."""
from __future__ import annotations

import math
import signal
import subprocess

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from hrc_msgs.msg import GoalBelief, Scene, SceneObject

from harness import INSTALL, reliable

CANS = {"can_a": (0.45, -0.25, 0.72), "can_b": (0.45, 0.25, 0.72)}
HEIGHT = 0.12


def scene_msg(g, cans=CANS, humans=("human",)):
    msg = Scene()
    msg.header.frame_id = "world"
    msg.header.stamp = g.node.get_clock().now().to_msg()
    msg.scenario = "test"
    msg.table_pose.position.x, msg.table_pose.position.y, msg.table_pose.position.z = 0.55, 0.0, 0.36
    msg.table_pose.orientation.w = 1.0
    msg.table_size.x, msg.table_size.y, msg.table_size.z = 0.8, 1.2, 0.72
    for cid, (x, y, z) in cans.items():
        o = SceneObject(id=cid, radius=0.03, height=HEIGHT)
        o.position.x, o.position.y, o.position.z = x, y, z
        msg.objects.append(o)
    msg.human_ids = list(humans)
    return msg


def hand_msg(g, p, stamp=None, frame="world"):
    msg = PointStamped()
    msg.header.frame_id = frame
    msg.header.stamp = stamp or g.node.get_clock().now().to_msg()
    msg.point.x, msg.point.y, msg.point.z = (float(c) for c in p)
    return msg


def path_to(start, goal, n):
    return [tuple(s + (e - s) * k / n for s, e in zip(start, goal)) for k in range(n)]


def diag(msgs, human="human"):
    for m in reversed(msgs):
        for st in m.status:
            if st.name == f"belief_tracker: {human}":
                return {kv.key: kv.value for kv in st.values}
    return {}


def send_and_wait(g, pub, beliefs, p, timeout=10.0):
    """Publish one hand point and wait for the belief computed from it (matched by stamp)."""
    msg = hand_msg(g, p)
    key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
    pub.publish(msg)
    found = beliefs.wait_for(lambda ms: any((m.header.stamp.sec, m.header.stamp.nanosec) == key
                                            for m in ms), timeout=timeout)
    return next(m for m in found if (m.header.stamp.sec, m.header.stamp.nanosec) == key)


def start_tracker(g, *params):
    argv = [g.exe("hrc_belief", "belief_tracker")]
    if params:
        argv += ["--ros-args", *params]
    return g.start("belief", argv)


def test_scripted_reach_bad_inputs_and_stale_decay(ros_graph):
    g = ros_graph
    beliefs = g.collect("/human/goal_belief", GoalBelief, qos=reliable(200))
    diags = g.collect("/diagnostics", DiagnosticArray, qos=reliable(20))
    scene_pub = g.publisher("/scene", Scene, qos=reliable(1, transient_local=True))
    hand_pub = g.publisher("/human/hand", PointStamped, qos=reliable(50))
    # rest_speed low: the test's pace is not a hand's, a slow step must not count as a rest
    start_tracker(g, "-p", "stale_timeout_s:=1.5", "-p", "decay_tau_s:=0.5",
                  "-p", "diagnostics_period_s:=0.2", "-p", "rest_speed:=0.01")
    g.wait_for_subscriber("/human/hand", timeout=30)
    g.wait_for_topic("/human/goal_belief", timeout=30)
    scene_pub.publish(scene_msg(g))
    diags.wait_for(lambda ms: diag(ms).get("goals") == "2", timeout=15)

    # A straight reach toward can_b's top: its probability rises monotonically toward 1.
    goal_b = (CANS["can_b"][0], CANS["can_b"][1], CANS["can_b"][2] + HEIGHT)
    got = [send_and_wait(g, hand_pub, beliefs, p) for p in path_to((1.2, 0.0, 0.95), goal_b, 10)]
    p_b = [m.probabilities[list(m.goal_ids).index("can_b")] for m in got]
    assert list(got[-1].goal_ids) == ["can_a", "can_b"]
    assert p_b[0] == 0.5
    assert all(b >= a for a, b in zip(p_b, p_b[1:])) and p_b[-1] > 0.99
    assert all(abs(sum(m.probabilities) - 1.0) < 1e-9 and not m.stale for m in got)
    assert got[-1].points_in_reach == 10

    # Bad points: NaN, out of order, far outside, wrong frame. All counted, none used.
    old_stamp = got[-1].header.stamp
    old_stamp.nanosec = old_stamp.nanosec - 1_000_000 if old_stamp.nanosec >= 1_000_000 else 0
    old = hand_msg(g, (0.9, 0.1, 0.9), stamp=old_stamp)
    for msg in (hand_msg(g, (math.nan, 0.0, 0.9)), old, hand_msg(g, (40.0, 0.0, 0.9)),
                hand_msg(g, (0.9, 0.0, math.inf)), hand_msg(g, (0.9, 0.1, 0.9), frame="map")):
        hand_pub.publish(msg)
    d = diags.wait_for(lambda ms: int(diag(ms).get("dropped_total", 0)) >= 5, timeout=15)
    d = diag(d)
    assert d["dropped_non_finite"] == "2" and d["dropped_out_of_order"] == "1"
    assert d["dropped_outside_workspace"] == "1" and d["dropped_wrong_frame"] == "1"
    assert d["accepted"] == "10"
    # the same counts under the keys every hrc node uses on /diagnostics
    assert d["rejected.hand.non_finite"] == "2" and d["rejected.hand.out_of_order"] == "1"
    assert d["rejected_total"] == "5"
    nxt = send_and_wait(g, hand_pub, beliefs, goal_b)
    assert nxt.points_in_reach == 11 and not nxt.stale        # the bad ones were not used
    assert nxt.probabilities[1] > 0.99

    # Silence: stale beliefs on the timer, decaying toward the uniform prior.
    stale = beliefs.wait_for(
        lambda ms: any(m.stale and max(m.probabilities) < 0.6 for m in ms), timeout=15)
    decaying = [max(m.probabilities) for m in stale if m.stale]
    assert decaying[0] > decaying[-1] and all(b <= a + 1e-12 for a, b in zip(decaying, decaying[1:]))
    assert diag(diags.wait_for(lambda ms: int(diag(ms).get("stale_beliefs_published", 0)) > 0,
                               timeout=10))["dropped_total"] == "5"
    # the stale-hand watchdog fired once for this silence, and says so on /diagnostics
    assert diag(diags.wait_for(lambda ms: diag(ms).get("watchdog.hand.human") == "1",
                               timeout=10))["watchdog_total"] == "1"

    # The can is taken (the scene changes): the belief renormalises over what is left.
    scene_pub.publish(scene_msg(g, {"can_a": CANS["can_a"]}))
    left = beliefs.wait_for(lambda ms: any(list(m.goal_ids) == ["can_a"] for m in ms), timeout=15)
    assert [m for m in left if list(m.goal_ids) == ["can_a"]][-1].probabilities[0] == 1.0


def test_two_humans_and_clean_sigterm(ros_graph):
    g = ros_graph
    left = g.collect("/left/goal_belief", GoalBelief, qos=reliable(50))
    right = g.collect("/right/goal_belief", GoalBelief, qos=reliable(50))
    scene_pub = g.publisher("/scene", Scene, qos=reliable(1, transient_local=True))
    pubs = {h: g.publisher(f"/{h}/hand", PointStamped, qos=reliable(20)) for h in ("left", "right")}
    diags = g.collect("/diagnostics", DiagnosticArray, qos=reliable(20))
    # human_ids '*': the humans are the ones /scene lists
    proc = start_tracker(g, "-p", "human_ids:=['*']", "-p", "diagnostics_period_s:=0.2",
                         "-p", "rest_speed:=0.01")
    g.wait_for_subscriber("/scene", timeout=30)
    scene_pub.publish(scene_msg(g, humans=("left", "right", "bad/name")))
    for h in ("left", "right"):
        g.wait_for_subscriber(f"/{h}/hand", timeout=30)
    diags.wait_for(lambda ms: diag(ms, "right").get("goals") == "2", timeout=15)
    assert diag(diags.messages, "right")["bad_scene_objects"] == "1"     # "bad/name"
    goal_a = (CANS["can_a"][0], CANS["can_a"][1], CANS["can_a"][2] + HEIGHT)
    goal_b = (CANS["can_b"][0], CANS["can_b"][1], CANS["can_b"][2] + HEIGHT)
    for pl, pr in zip(path_to((1.2, -0.1, 0.95), goal_a, 8), path_to((1.2, 0.1, 0.95), goal_b, 8)):
        ml = send_and_wait(g, pubs["left"], left, pl)
        mr = send_and_wait(g, pubs["right"], right, pr)
    assert ml.human_id == "left" and mr.human_id == "right"
    assert ml.probabilities[0] > 0.99 and mr.probabilities[1] > 0.99

    proc.signal_group(signal.SIGTERM)
    assert proc.popen.wait(timeout=15) == 0
    assert "shutting down" in proc.output()


def test_help_exits_without_ros():
    exe = INSTALL / "hrc_belief" / "lib" / "hrc_belief" / "belief_tracker"
    out = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0
    assert "hypotheses" in out.stdout and "stale_timeout_s" in out.stdout and "/<id>/hand" in out.stdout
    assert "belief_tracker: humans" not in out.stdout + out.stderr


def test_garbage_scenes_and_points_do_not_kill_it(ros_graph):
    import random
    from builtin_interfaces.msg import Time
    g = ros_graph
    diags = g.collect("/diagnostics", DiagnosticArray, qos=reliable(20))
    beliefs = g.collect("/human/goal_belief", GoalBelief, qos=reliable(50))
    start_tracker(g, "-p", "diagnostics_period_s:=0.2")
    g.wait_for_subscriber("/human/hand", timeout=30)
    scene_pub = g.publisher("/scene", Scene, qos=reliable(1, transient_local=True))
    hand_pub = g.publisher("/human/hand", PointStamped, qos=reliable(100))
    # both directions matched before the burst: a sane scene and point get through first
    scene_pub.publish(scene_msg(g))
    diags.wait_for(lambda ms: diag(ms).get("goals") == "2", timeout=15)
    send_and_wait(g, hand_pub, beliefs, (1.2, 0.0, 0.95))
    rng = random.Random(7)
    vals = [math.nan, math.inf, -math.inf, 0.0, 1e308, -1e308, 1.0, -5.0]
    for i in range(60):
        m = Scene()
        m.table_pose.position.x = rng.choice(vals)
        m.table_size.x, m.table_size.y, m.table_size.z = (rng.choice(vals) for _ in range(3))
        for k in range(rng.randint(1, 50)):
            o = SceneObject(id=rng.choice(["", "a", f"c{k}"]), height=rng.choice(vals))
            o.position.x = math.nan if k == 0 else rng.choice(vals)
            o.position.z = rng.choice(vals)
            m.objects.append(o)
        m.human_ids = [rng.choice(["human", "", "x/y"])]
        scene_pub.publish(m)
        q = hand_msg(g, (rng.choice(vals), 0.0, rng.choice(vals + [0.9])),
                     frame=rng.choice(["world", "", "map"]))
        if rng.random() < 0.3:
            q.header.stamp = Time(sec=rng.randint(0, 2**31 - 1), nanosec=rng.randint(0, 10**9 - 1))
        hand_pub.publish(q)
    diags.wait_for(lambda ms: int(diag(ms).get("bad_scene_objects", 0)) > 0
                   and int(diag(ms).get("dropped_total", 0)) > 0, timeout=15)
    scene_pub.publish(scene_msg(g))        # then a sane scene and points: it still works
    for k in range(40):                    # (a garbage scene may still be in flight at first)
        m = send_and_wait(g, hand_pub, beliefs, (1.1 - 0.01 * k, 0.05, 0.95))
        if list(m.goal_ids) == ["can_a", "can_b"]:
            break
    assert list(m.goal_ids) == ["can_a", "can_b"] and abs(sum(m.probabilities) - 1) < 1e-9
    assert diag(diags.messages)["core_rejected"] == "0"     # the filter caught everything
