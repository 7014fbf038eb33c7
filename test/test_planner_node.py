"""The planner node over DDS: it clears the table with the world, human and belief tracker,
its commands are well-formed JointTrajectory messages, and it brakes when the hand is silent."""
from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from hrc_msgs.msg import PlannerStatus, TaskStatus
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from harness import reliable

from hrc_prm.robot import JOINT_NAMES, RobotModel
from hrc_prm.scenario import load_scenario


def start_planner(g, *params):
    g.start("planner", [g.exe("hrc_planner", "planner"), "--ros-args", "-p", "scenario:=default",
                        "-p", "time_budget_s:=0.05", *params])


def scene_msg(sc):
    """The scenario's /scene, as the world sends it (every can on the table)."""
    from hrc_msgs.msg import Scene, SceneObject

    scene = Scene(scenario=sc.name)
    scene.header.frame_id = "world"
    for c in sc.cans:
        o = SceneObject(id=c.id, radius=float(c.radius), height=float(c.height))
        o.position.x, o.position.y, o.position.z = (float(v) for v in c.position)
        scene.objects.append(o)
    return scene


def check_trajectory(msg, robot):
    """A command is a stop (no points) or a path of way points at rest, in time order."""
    assert list(msg.joint_names) == list(JOINT_NAMES)
    last_t = 0.0
    for pt in msg.points:
        q = np.asarray(pt.positions)
        assert q.shape == (6,) and np.all(np.isfinite(q))
        assert list(pt.velocities) == [0.0] * 6
        assert np.all(q >= robot.joint_lower - 1e-6) and np.all(q <= robot.joint_upper + 1e-6)
        t = pt.time_from_start.sec + 1e-9 * pt.time_from_start.nanosec
        assert t > last_t
        last_t = t


def test_planner_clears_the_default_table_with_world_human_and_belief(ros_graph):
    g = ros_graph
    robot = RobotModel.for_scenario(load_scenario("default"))
    status = g.collect("/task_status", TaskStatus, qos=reliable(10, transient_local=True))
    commands = g.collect("/arm_controller/joint_trajectory", JointTrajectory, qos=reliable(100))
    planner_status = g.collect("/planner/status", PlannerStatus, qos=reliable(100))
    g.start("world", [g.exe("hrc_sim", "world"), "--ros-args", "-p", "scenario:=default"])
    g.start("belief", [g.exe("hrc_belief", "belief_tracker")])
    start_planner(g)
    g.wait_for_topic("/planner/status", timeout=30)
    g.start("human", [g.exe("hrc_sim", "human"), "--ros-args", "-p", "scenario:=default",
                      "-p", "seed:=1"])
    done = status.wait_for(lambda msgs: any(m.done for m in msgs), timeout=90)
    final = [m for m in done if m.done][-1]
    assert "robot" in list(final.taken_by), f"the robot took nothing: {list(final.taken_by)}"
    cmds = commands.messages
    assert len(cmds) > 10
    for msg in cmds:
        check_trajectory(msg, robot)
    assert sum(1 for m in cmds if m.points) > 10     # paths, not only stops
    sts = planner_status.messages
    assert any(s.action == "move_to_goal" and s.target_id for s in sts)
    planned = [s for s in sts if s.trials > 0]
    assert planned and all(s.algorithm == "despot" and s.scenarios > 0 for s in planned)


def test_planner_brakes_when_the_hand_is_silent(ros_graph):
    g = ros_graph
    joints = g.collect("/joint_states", JointState, qos=reliable(10))
    planner_status = g.collect("/planner/status", PlannerStatus, qos=reliable(100))
    commands = g.collect("/arm_controller/joint_trajectory", JointTrajectory, qos=reliable(100))
    g.start("world", [g.exe("hrc_sim", "world"), "--ros-args", "-p", "scenario:=default"])
    start_planner(g)   # no human node: /human/hand stays silent
    msgs = planner_status.wait_for(lambda m: len(m) >= 10, timeout=40)
    assert all(m.action == "brake" and "stale hand" in m.reason for m in msgs[-5:])
    # The brake keeps the arm at its home pose: every command is the world's stop (no points).
    joints.wait_for(count=5, timeout=10)
    q = np.asarray(joints.messages[-1].position)
    home = RobotModel.for_scenario(load_scenario("default")).home
    assert np.allclose(q, home, atol=1e-3)
    assert commands.messages and all(len(msg.points) == 0 for msg in commands.messages)


def test_planner_help_lists_parameters_without_ros():
    exe = __import__("harness").RosGraph.exe("hrc_planner", "planner")
    out = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    for name in ("algorithm", "time_budget_s", "num_scenarios", "r_hum", "hand_timeout_s",
                 "stopping_margin"):
        assert name in out.stdout


def test_planner_rejects_an_unknown_algorithm(ros_graph):
    g = ros_graph
    p = g.start("planner", [g.exe("hrc_planner", "planner"), "--ros-args", "-p", "algorithm:=magic"])
    assert g.wait_until(lambda: not p.alive(), 30)
    assert p.popen.returncode == 2          # a usage error: the parameter and its choices
    assert "algorithm='magic'" in p.output() and "despot" in p.output()
    # the clairvoyant plans from the simulated people's future: headless only
    c = g.start("clairvoyant", [g.exe("hrc_planner", "planner"), "--ros-args", "-p",
                                "algorithm:=clairvoyant"])
    assert g.wait_until(lambda: not c.alive(), 30)
    assert c.popen.returncode == 2 and "headless" in c.output()


@pytest.mark.realtime
def test_planner_watchdogs_and_input_checks_with_scripted_inputs(ros_graph):
    """The planner alone, fed by the test: it brakes until /scene arrives, plans while joint
    states, hand and belief flow, brakes (and counts a watchdog firing) when the belief or the
    joint state stops, plans again when they are back, and counts rejected inputs."""
    import threading
    import time

    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped
    from hrc_msgs.msg import GoalBelief, SafetyEvent, Scene

    g = ros_graph
    sc = load_scenario("default")
    robot = RobotModel.for_scenario(sc)
    status = g.collect("/planner/status", PlannerStatus, qos=reliable(500))
    diags = g.collect("/diagnostics", DiagnosticArray, qos=reliable(50))
    events = g.collect("/safety/events", SafetyEvent, qos=reliable(50))
    commands = g.collect("/arm_controller/joint_trajectory", JointTrajectory, qos=reliable(500))
    pub_js = g.publisher("/joint_states", JointState, qos=reliable(10))
    pub_hand = g.publisher("/human/hand", PointStamped, qos=reliable(10))
    pub_belief = g.publisher("/human/goal_belief", GoalBelief, qos=reliable(10))
    pub_scene = g.publisher("/scene", Scene, qos=reliable(1, transient_local=True))
    on = {"joints": True, "hand": True, "belief": True}
    stop = threading.Event()
    cans = [c.id for c in sc.cans]

    def feed():
        k = 0
        while not stop.is_set():
            now = g.node.get_clock().now().to_msg()
            if on["joints"]:
                js = JointState(name=list(JOINT_NAMES), position=[float(x) for x in robot.home],
                                velocity=[0.0] * 6)
                js.header.stamp = now
                pub_js.publish(js)
            if k % 2 == 0 and on["hand"]:
                h = PointStamped()
                h.header.stamp, h.header.frame_id = now, "world"
                h.point.x, h.point.y, h.point.z = (float(v) for v in sc.humans[0].start)
                pub_hand.publish(h)
            if k % 2 == 0 and on["belief"]:
                b = GoalBelief(human_id="human", goal_ids=cans,
                               probabilities=[1.0 / len(cans)] * len(cans))
                b.header.stamp, b.header.frame_id = now, "world"
                pub_belief.publish(b)
            k += 1
            time.sleep(0.01)

    def planner_diag():
        for m in reversed(diags.messages):
            for st in m.status:
                if st.name == "hrc_planner/planner":
                    return {kv.key: kv.value for kv in st.values}
        return {}

    def since(t):
        return [m for m in status.messages
                if m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec >= t]

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    try:
        start_planner(g, "-p", "log_throttle_s:=0.2")
        # no /scene yet: braking, and saying why
        status.wait_for(lambda ms: len(ms) >= 5, timeout=40)
        assert all(m.action == "brake" and "no scene" in m.reason for m in status.messages[-3:])
        scene = scene_msg(sc)
        bad = Scene(scenario=sc.name)         # a duplicate can: rejected as a whole
        bad.objects = [scene.objects[0], scene.objects[0]]
        pub_scene.publish(bad)
        diags.wait_for(lambda ms: planner_diag().get("rejected.scene.duplicate_id") == "1", timeout=10)
        assert all(m.action == "brake" and "no scene" in m.reason for m in status.messages[-3:])
        pub_scene.publish(scene)
        status.wait_for(lambda ms: any(m.action != "brake" for m in ms[-3:]), timeout=20)

        # the belief stops: brake within the timeout (+ a control step), a watchdog firing
        t = time.time()
        on["belief"] = False
        got = status.wait_for(lambda ms: any("stale belief" in m.reason for m in since(t)), timeout=10)
        first = next(m for m in since(t) if "stale belief" in m.reason)
        assert first.header.stamp.sec + 1e-9 * first.header.stamp.nanosec - t < 0.5
        assert got
        diags.wait_for(lambda ms: int(planner_diag().get("watchdog.belief.human", 0)) >= 1, timeout=10)
        events.wait_for(lambda ms: any(e.kind == SafetyEvent.WATCHDOG and e.agent_b == "belief.human"
                                       for e in ms), timeout=10)
        # back: planning again
        t = time.time()
        on["belief"] = True
        status.wait_for(lambda ms: any(m.action != "brake" for m in since(t)), timeout=20)
        # the joint state stops: the world's stop (an empty trajectory, which needs no joint
        # state) at every control step, until the joint states come back
        t = time.time()
        on["joints"] = False
        status.wait_for(lambda ms: any("stale joint state" in m.reason for m in since(t)), timeout=10)
        diags.wait_for(lambda ms: int(planner_diag().get("watchdog.joint_state", 0)) >= 1, timeout=10)
        n_cmd = len(commands.messages)
        commands.wait_for(lambda ms: len(ms) >= n_cmd + 3, timeout=10)
        assert all(len(m.points) == 0 for m in commands.messages[n_cmd:])
        t = time.time()
        on["joints"] = True
        commands.wait_for(lambda ms: any(len(m.points) > 0 for m in ms[n_cmd:]), timeout=10)
        status.wait_for(lambda ms: any(m.action != "brake" for m in since(t)), timeout=20)

        # wrong values: counted per kind, never used. Sent again until counted: under load a
        # single message can be pushed out of the planner's queue by the feeder's stream.
        def send_bad():
            for p in ((math.nan, 0.0, 0.9), (40.0, 0.0, 0.9)):
                h = PointStamped()
                h.header.stamp, h.header.frame_id = g.node.get_clock().now().to_msg(), "world"
                h.point.x, h.point.y, h.point.z = p
                pub_hand.publish(h)
            pub_belief.publish(GoalBelief(human_id="human", goal_ids=["can_0", "can_77"],
                                          probabilities=[0.5, 0.5]))
            js = JointState(name=list(JOINT_NAMES)[:5], position=[0.0] * 5)
            js.header.stamp = g.node.get_clock().now().to_msg()
            pub_js.publish(js)

        keys = ("rejected.hand.non_finite", "rejected.hand.outside_workspace",
                "rejected.goal_belief.unknown_id", "rejected.joint_state.joint_names")
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            send_bad()
            d = planner_diag()
            if all(int(d.get(k, 0)) >= 1 for k in keys):
                break
            time.sleep(0.3)
        d = planner_diag()
        assert all(int(d.get(k, 0)) >= 1 for k in keys), d
        assert d["rejected.scene.duplicate_id"] == "1"
        assert int(d["rejected_total"]) >= 5
        assert all(np.all(np.isfinite(np.asarray(pt.positions)))
                   for msg in commands.messages for pt in msg.points)
    finally:
        stop.set()
        feeder.join(timeout=5)


def test_watchdogs_age_inputs_in_sim_time_under_use_sim_time(ros_graph):
    """A bag replayed at a quarter of its speed: /clock runs at 0.25 x wall time and inputs
    come every 0.2 s of wall time (0.05 s of sim time). With use_sim_time the watchdogs age
    them on the node's clock, so the planner plans; on wall time the 0.1 s hand timeout would
    call them stale and it would brake."""
    import threading
    import time

    from geometry_msgs.msg import PointStamped
    from hrc_msgs.msg import GoalBelief, Scene
    from rosgraph_msgs.msg import Clock

    g = ros_graph
    sc = load_scenario("default")
    robot = RobotModel.for_scenario(sc)
    status = g.collect("/planner/status", PlannerStatus, qos=reliable(500))
    pub_clock = g.publisher("/clock", Clock, qos=reliable(10))
    pub_js = g.publisher("/joint_states", JointState, qos=reliable(10))
    pub_hand = g.publisher("/human/hand", PointStamped, qos=reliable(10))
    pub_belief = g.publisher("/human/goal_belief", GoalBelief, qos=reliable(10))
    pub_scene = g.publisher("/scene", Scene, qos=reliable(1, transient_local=True))
    cans = [c.id for c in sc.cans]
    scene = scene_msg(sc)
    stop = threading.Event()
    sim = {"t": 1000.0}

    def stamp():
        t = sim["t"]
        return Time(sec=int(t), nanosec=int(round((t % 1) * 1e9)) % 1_000_000_000)

    def clock():
        t0 = time.monotonic()
        while not stop.is_set():
            sim["t"] = 1000.0 + 0.25 * (time.monotonic() - t0)
            pub_clock.publish(Clock(clock=stamp()))
            time.sleep(0.005)

    def feed():
        while not stop.is_set():
            now = stamp()
            js = JointState(name=list(JOINT_NAMES), position=[float(x) for x in robot.home],
                            velocity=[0.0] * 6)
            js.header.stamp = now
            pub_js.publish(js)
            h = PointStamped()
            h.header.stamp, h.header.frame_id = now, "world"
            h.point.x, h.point.y, h.point.z = (float(v) for v in sc.humans[0].start)
            pub_hand.publish(h)
            b = GoalBelief(human_id="human", goal_ids=cans, probabilities=[1.0 / len(cans)] * len(cans))
            b.header.stamp, b.header.frame_id = now, "world"
            pub_belief.publish(b)
            time.sleep(0.2)

    threads = [threading.Thread(target=f, daemon=True) for f in (clock, feed)]
    for th in threads:
        th.start()
    try:
        pub_scene.publish(scene)
        start_planner(g, "-p", "use_sim_time:=true")
        got = status.wait_for(lambda ms: sum(m.action != "brake" for m in ms) >= 12, timeout=90)
        first = next(i for i, m in enumerate(got) if m.action != "brake")
        after = got[first:]                                                # once inputs flow
        stale = [m.reason for m in after if "stale" in m.reason]
        # on wall time every decision is a stale brake; on a loaded machine the planner's
        # /clock can lag now and then, so a few stale ones are tolerated
        assert len(stale) <= len(after) // 4, (len(stale), len(after), stale[:3])
    finally:
        stop.set()
        for th in threads:
            th.join(2.0)
