"""hrc_sim's world and human nodes as real processes over DDS (isolated domain per test)."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from hrc_msgs.msg import HumanGoal, SafetyEvent, Scene, TaskStatus
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from harness import reliable

from hrc_prm.robot import JOINT_NAMES, RobotModel
from hrc_prm.scenario import load_scenario

FAST_HUMAN = ["-p", "speed:=2.0", "-p", "linger:=0.2", "-p", "drop_pause:=0.05",
              "-p", "start_delay:=0.0", "-p", "seed:=3"]


WORLD_UNGUARDED = ["-p", "safety_enabled:=false", "-p", "command_timeout_s:=0.0"]


def start_world(g, *params):
    g.start("world", [g.exe("hrc_sim", "world"), "--ros-args", "-p", "scenario:=default",
                      *params])
    g.wait_for_topic("/joint_states", timeout=30)
    g.wait_for_subscriber("/arm_controller/joint_trajectory", timeout=30)


def trajectory(names, points, velocities=None):
    msg = JointTrajectory()
    msg.joint_names = list(names)
    for q, t in points:
        pt = JointTrajectoryPoint()
        pt.positions = [float(x) for x in q]
        if velocities is not None:
            pt.velocities = [float(v) for v in velocities]
        pt.time_from_start = Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9)))
        msg.points.append(pt)
    return msg


def diag_values(msgs, name="hrc_sim/world"):
    for m in reversed(msgs):
        for st in m.status:
            if st.name == name:
                return {kv.key: kv.value for kv in st.values}
    return {}


def test_world_and_human_clear_the_default_table(ros_graph):
    g = ros_graph
    status = g.collect("/task_status", TaskStatus, qos=reliable(10, transient_local=True))
    goals = g.collect("/human/true_goal", HumanGoal, qos=reliable(50, transient_local=True))
    joints = g.collect("/joint_states", JointState, qos=reliable(10))
    events = g.collect("/safety/events", SafetyEvent, qos=reliable(100))
    scene = g.collect("/scene", Scene, qos=reliable(1, transient_local=True))
    start_world(g)
    g.start("human", [g.exe("hrc_sim", "human"), "--ros-args", "-p", "scenario:=default",
                      *FAST_HUMAN])
    msgs = status.wait_for(lambda ms: any(m.done for m in ms), timeout=60)
    final = next(m for m in msgs if m.done)
    assert final.total == 6 and not final.remaining_ids
    assert sorted(final.taken_ids) == [f"can_{i}" for i in range(6)]
    assert set(final.taken_by) == {"human"}
    # the latched scene ends empty; the human said what it went for (its first goals may
    # predate discovery of this test node: the true goal is latched with depth 1)
    scene.wait_for(lambda ms: ms and not ms[-1].objects, timeout=5)
    seen = {m.goal_id for m in goals.messages} - {""}
    assert seen and seen <= set(final.taken_ids)
    # after carrying the last can to the drop-off the human has nothing left to do
    goals.wait_for(lambda ms: ms[-1].phase == HumanGoal.IDLE and ms[-1].goal_id == "", timeout=10)
    home = RobotModel().home
    moved = not all(np.allclose(m.position, home, atol=1e-9) for m in joints.messages)
    kinds = {m.kind for m in events.messages}
    # the idle arm holds its home pose, unless it backed away from a (fast) hand
    assert not moved or SafetyEvent.RETREAT in kinds, "the idle arm moved on its own"
    assert SafetyEvent.CONTACT not in kinds


def test_two_humans_each_on_their_own_topics(ros_graph):
    g = ros_graph
    status = g.collect("/task_status", TaskStatus, qos=reliable(10, transient_local=True))
    g.start("world", [g.exe("hrc_sim", "world"), "--ros-args", "-p", "scenario:=two_humans"])
    g.start("human", [g.exe("hrc_sim", "human"), "--ros-args", "-p", "scenario:=two_humans",
                      *FAST_HUMAN])
    for hid in ("human_1", "human_2"):
        g.wait_for_topic(f"/{hid}/hand", timeout=30)
    msgs = status.wait_for(lambda ms: any(m.done for m in ms), timeout=60)
    final = next(m for m in msgs if m.done)
    assert final.total == 12 and len(final.taken_ids) == 12
    assert set(final.taken_by) == {"human_1", "human_2"}


def test_trajectory_moves_the_arm_within_the_speed_limit(ros_graph):
    g = ros_graph
    joints = g.collect("/joint_states", JointState, qos=reliable(1000))
    # One long scripted motion: no planner stream (dead-man) and no hand (the safety layer
    # would slow the arm for a hand it has not seen yet); both are tested in test_world_safety.
    start_world(g, *WORLD_UNGUARDED)
    robot = RobotModel()
    target = robot.home + np.array([0.6, 0.25, -0.3, 0.4, 0.3, -0.5])
    assert robot.within_limits(target)
    pub = g.publisher("/arm_controller/joint_trajectory", JointTrajectory)
    joints.wait_for(count=5, timeout=10)
    pub.publish(trajectory(JOINT_NAMES, [(target, 0.4)]))  # faster than the limits allow
    msgs = joints.wait_for(
        lambda ms: ms and np.allclose(ms[-1].position, target, atol=1e-3), timeout=15)
    q = np.array([m.position for m in msgs])
    v = np.array([m.velocity for m in msgs])
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs])
    limit = robot.velocity_limits
    assert np.all(np.abs(v) <= limit + 1e-9)
    # positions against wall time: never faster than the limit (one step of timer slack)
    dq = np.abs(np.diff(q, axis=0))
    dt = np.diff(t)[:, None] + 0.011
    assert np.all(dq <= limit * dt + 1e-9)
    assert np.abs(v).max() > 0.5 * limit.max(), "the motion used the available speed"
    assert np.allclose(q[-1], target, atol=1e-3)


def test_motion_into_the_hand_path_is_a_safety_event(ros_graph):
    g = ros_graph
    events = g.collect("/safety/events", SafetyEvent, qos=reliable(100))
    # The world's metrics without its safety layer (which would stop the arm first).
    start_world(g, *WORLD_UNGUARDED)
    robot = RobotModel.for_scenario(load_scenario("default"))
    target = robot.home + np.array([0.0, 0.6, -0.6, 0.0, 0.0, 0.0])
    hand = g.publisher("/human/hand", PointStamped)
    g.wait_for_subscriber("/human/hand", timeout=10)
    p = robot.fk_ee(target)
    msg = PointStamped()
    msg.header.frame_id = "world"
    msg.point.x, msg.point.y, msg.point.z = (float(x) for x in p)
    for _ in range(5):
        hand.publish(msg)
        time.sleep(0.02)
    g.publisher("/arm_controller/joint_trajectory", JointTrajectory).publish(
        trajectory(JOINT_NAMES, [(target, 1.0)]))
    got = events.wait_for(lambda ms: any(m.kind == SafetyEvent.SEPARATION_VIOLATION for m in ms)
                          and any(m.kind == SafetyEvent.CONTACT for m in ms), timeout=15)
    viol = next(m for m in got if m.kind == SafetyEvent.SEPARATION_VIOLATION)
    assert viol.agent_b == "human" and viol.distance < 0.20


def test_each_bad_input_is_rejected_and_counted_while_the_world_runs(ros_graph):
    g = ros_graph
    joints = g.collect("/joint_states", JointState, qos=reliable(10))
    diag = g.collect("/diagnostics", DiagnosticArray, qos=reliable(50))
    events = g.collect("/safety/events", SafetyEvent, qos=reliable(100))
    start_world(g)
    robot = RobotModel()
    home = list(robot.home)
    names = list(JOINT_NAMES)
    beyond = list(home)
    beyond[2] = float(robot.joint_upper[2]) + 0.5
    bad = {
        "unknown joint": trajectory(names[:5] + ["gripper_joint"], [(home, 1.0)]),
        "missing joint": trajectory(names[:5], [(home[:5], 1.0)]),
        "NaN": trajectory(names, [([math.nan] + home[1:], 1.0)]),
        "inf": trajectory(names, [(home[:5] + [math.inf], 1.0)]),
        "outside limits": trajectory(names, [(beyond, 1.0)]),
        "velocity NaN": trajectory(names, [(home, 1.0)], velocities=[math.nan] * 6),
        "velocity beyond the limit": trajectory(names, [(home, 1.0)],
                                                velocities=[4.0] + [0.0] * 5),
        "velocity count": trajectory(names, [(home, 1.0)], velocities=[0.0] * 3),
    }
    pub = g.publisher("/arm_controller/joint_trajectory", JointTrajectory)
    for msg in bad.values():
        pub.publish(msg)
    hand = g.publisher("/human/hand", PointStamped)
    g.wait_for_subscriber("/human/hand", timeout=10)
    nan_hand = PointStamped()
    nan_hand.header.frame_id = "world"
    nan_hand.point.x = math.nan
    hand.publish(nan_hand)
    expected = len(bad) + 1
    diag.wait_for(lambda ms: int(diag_values(ms).get("rejected_total", 0)) >= expected,
                  timeout=15)
    vals = diag_values(diag.messages)
    assert int(vals["rejected_total"]) == expected
    assert int(vals["rejected.trajectory.joint_names"]) == 2
    assert int(vals["rejected.hand.point"]) == 1
    assert int(vals["rejected.trajectory.points[0].velocities"]) == 3
    assert int(vals["accepted_trajectories"]) == 0
    assert sum(m.kind == SafetyEvent.REJECTED_INPUT for m in events.messages) == expected
    # still running, and the arm never moved
    joints.clear()
    later = joints.wait_for(count=20, timeout=10)
    assert all(np.allclose(m.position, home, atol=1e-12) for m in later)
    assert all(p.alive() for p in g.processes)


def test_world_help_runs_without_ros(ros_graph):
    import subprocess
    out = subprocess.run([ros_graph.exe("hrc_sim", "world"), "--help"], capture_output=True,
                         text=True, timeout=30)
    assert out.returncode == 0 and "scenario" in out.stdout and "/joint_states" in out.stdout


def test_a_reacting_human_waits_for_the_arm_and_counts_bad_joint_states(ros_graph):
    """With a target clearance beyond the table every can is the arm's, and the hand waits
    (patience beyond the test: out of patience it would reach past the standing arm);
    a /joint_states without the arm's joints is rejected and counted, not fatal."""
    g = ros_graph
    diag = g.collect("/diagnostics", DiagnosticArray, qos=reliable(50))
    hands = g.collect("/human/hand", PointStamped, qos=reliable(200))
    start_world(g)
    g.start("human", [g.exe("hrc_sim", "human"), "--ros-args", "-p", "scenario:=default",
                      *FAST_HUMAN, "-p", "reaction:=typical",
                      "-p", "reaction_target_clear_m:=3.0", "-p", "reaction_slow_distance_m:=4.0",
                      "-p", "reaction_rechoose_prob:=0.0", "-p", "reaction_patience_s:=600.0"])
    g.wait_for_subscriber("/joint_states", timeout=30)
    bad = JointState()
    bad.name = list(JOINT_NAMES[:5])
    bad.position = [0.0] * 5
    pub = g.publisher("/joint_states", JointState)
    g.wait_until(lambda: pub.get_subscription_count() >= 1, timeout=10)
    human = lambda ms: diag_values(ms, "hrc_sim/human")
    rejected = lambda ms: int(human(ms).get("rejected.joint_states.name", 0)) >= 1
    deadline = time.monotonic() + 20.0     # best effort: the first sample may be lost
    while not rejected(diag.messages) and time.monotonic() < deadline:
        pub.publish(bad)
        g.wait_until(lambda: rejected(diag.messages), timeout=1.5)
    msgs = diag.wait_for(lambda ms: rejected(ms) and float(human(ms).get("human.waited_s", 0.0))
                         >= 1.0, timeout=30)
    vals = human(msgs)
    assert int(vals["joint_states"]) > 10
    assert int(vals["rejected_total"]) == int(vals["rejected.joint_states.name"]) >= 1
    hands.clear()
    pts = np.array([[m.point.x, m.point.y, m.point.z] for m in hands.wait_for(count=20, timeout=10)])
    assert np.ptp(pts, axis=0).max() == 0.0          # standing still
    assert all(p.alive() for p in g.processes)
