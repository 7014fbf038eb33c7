"""The planner node over DDS: it clears the table with the world, human and belief tracker,
its commands are well-formed JointTrajectory messages, and it brakes when the hand is silent."""
from __future__ import annotations

import math
import subprocess

import numpy as np
from hrc_msgs.msg import PlannerStatus, TaskStatus
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from harness import reliable

from hrc_prm.robot import JOINT_NAMES, RobotModel
from hrc_prm.scenario import load_scenario


def start_planner(g, *params):
    g.start("planner", [g.exe("hrc_planner", "planner"), "--ros-args", "-p", "scenario:=default",
                        "-p", "time_budget_s:=0.05", *params])


def check_trajectory(msg, robot):
    assert list(msg.joint_names) == list(JOINT_NAMES)
    assert len(msg.points) >= 1
    last_t = 0.0
    for pt in msg.points:
        q = np.asarray(pt.positions)
        assert q.shape == (6,) and np.all(np.isfinite(q))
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
    # The brake keeps the arm at its home pose: every command ends where the arm stands.
    joints.wait_for(count=5, timeout=10)
    q = np.asarray(joints.messages[-1].position)
    home = RobotModel.for_scenario(load_scenario("default")).home
    assert np.allclose(q, home, atol=1e-3)
    for msg in commands.messages:
        assert np.allclose(msg.points[-1].positions, home, atol=1e-3)


def test_planner_help_lists_parameters_without_ros():
    exe = __import__("harness").RosGraph.exe("hrc_planner", "planner")
    out = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    for name in ("algorithm", "time_budget_s", "num_scenarios", "r_hum", "hand_timeout_s"):
        assert name in out.stdout


def test_planner_rejects_an_unknown_algorithm(ros_graph):
    g = ros_graph
    p = g.start("planner", [g.exe("hrc_planner", "planner"), "--ros-args", "-p", "algorithm:=magic"])
    assert g.wait_until(lambda: not p.alive(), 30)
    assert p.popen.returncode == 1
    assert "magic" in p.output()
