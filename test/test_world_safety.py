"""The world node's safety functions over DDS: input rules, speed and separation
monitoring, and the dead-man watchdog (real world process, isolated domain per test)."""
from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from hrc_msgs.msg import SafetyEvent
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from harness import reliable

from hrc_prm.robot import JOINT_NAMES, RobotModel
from hrc_prm.scenario import load_scenario


def start_world(g, *params):
    g.start("world", [g.exe("hrc_sim", "world"), "--ros-args", "-p", "scenario:=default",
                      *params])
    g.wait_for_topic("/joint_states", timeout=30)
    g.wait_for_subscriber("/arm_controller/joint_trajectory", timeout=30)
    g.wait_for_subscriber("/human/hand", timeout=30)


def to_time(t: float) -> Time:
    return Time(sec=int(math.floor(t)), nanosec=int(round((t - math.floor(t)) * 1e9)) % 1_000_000_000)


def now(g) -> float:
    return g.node.get_clock().now().nanoseconds * 1e-9


def trajectory(points, stamp: float = 0.0, velocities=None, nanosec=None):
    msg = JointTrajectory()
    msg.header.stamp = to_time(stamp) if stamp else Time()
    msg.joint_names = list(JOINT_NAMES)
    for q, t in points:
        pt = JointTrajectoryPoint()
        pt.positions = [float(x) for x in q]
        if velocities is not None:
            pt.velocities = [float(v) for v in velocities]
        pt.time_from_start = Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9))
                                      if nanosec is None else nanosec)
        msg.points.append(pt)
    return msg


def hand(p, stamp: float = 0.0, frame="world"):
    msg = PointStamped()
    msg.header.frame_id = frame
    msg.header.stamp = to_time(stamp) if stamp else Time()
    msg.point.x, msg.point.y, msg.point.z = (float(x) for x in p)
    return msg


def diag_values(msgs, name="hrc_sim/world"):
    for m in reversed(msgs):
        for st in m.status:
            if st.name == name:
                return {kv.key: kv.value for kv in st.values}
    return {}


class HandStream:
    """Publishes a hand point at 50 Hz (stamped now) from a thread, like the human node."""

    def __init__(self, g, point):
        self.g, self.point = g, np.asarray(point, float)
        self.pub = g.publisher("/human/hand", PointStamped)
        self._run = True
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    def _loop(self):
        while self._run:
            self.pub.publish(hand(self.point, now(self.g)))
            time.sleep(0.02)

    def stop(self):
        self._run = False
        self.thread.join(2.0)


def test_bad_stamps_limits_and_hand_points_are_rejected_and_counted(ros_graph):
    g = ros_graph
    joints = g.collect("/joint_states", JointState, qos=reliable(10))
    diag = g.collect("/diagnostics", DiagnosticArray, qos=reliable(50))
    events = g.collect("/safety/events", SafetyEvent, qos=reliable(100))
    # generous age limits: a loaded 2-core machine delays callbacks by up to ~0.7 s
    start_world(g, "-p", "max_stamp_age_s:=3.0", "-p", "max_hand_age_s:=2.0")
    home = list(RobotModel().home)
    traj = g.publisher("/arm_controller/joint_trajectory", JointTrajectory)
    hands = g.publisher("/human/hand", PointStamped)
    t = now(g)
    bad_traj = [
        trajectory([(home, 1.0)], stamp=t + 5.0),                   # from the future
        trajectory([(home, 1.0)], stamp=t - 5.0),                   # stale
        trajectory([(home, 1.0)], velocities=[0, 0, 9.0, 0, 0, 0]),  # beyond the speed limit
        trajectory([(home, 1.0)], nanosec=2_000_000_000),           # malformed duration
    ]
    for m in bad_traj:
        traj.publish(m)
    # a good stamped one, then its duplicate and an older one (out of order)
    t = now(g)
    traj.publish(trajectory([(home, 1.0)], stamp=t))
    time.sleep(0.05)
    traj.publish(trajectory([(home, 1.0)], stamp=t))
    traj.publish(trajectory([(home, 1.0)], stamp=t - 0.1))    # out of order
    t = now(g)
    hands.publish(hand((1.2, 0.15, 0.9), stamp=t))
    time.sleep(0.05)
    hands.publish(hand((1.2, 0.15, 0.9), stamp=t - 0.05))   # out of order
    hands.publish(hand((1.2, 0.15, 0.9), stamp=now(g) - 6.0))  # stale
    hands.publish(hand((1.2, 0.15, 25.0)))                   # outside the workspace
    expected = len(bad_traj) + 2 + 3
    diag.wait_for(lambda ms: int(diag_values(ms).get("rejected_total", 0)) >= expected,
                  timeout=15)
    time.sleep(0.3)
    vals = diag_values(diag.messages)
    assert int(vals["rejected_total"]) == expected, "\n".join(m.detail for m in events.messages)
    assert int(vals["rejected.trajectory.header.stamp"]) == 4
    assert int(vals["rejected.trajectory.points[0].velocities"]) == 1
    assert int(vals["rejected.trajectory.points[0].time_from_start"]) == 1
    assert int(vals["rejected.hand.header.stamp"]) == 2
    assert int(vals["rejected.hand.workspace"]) == 1
    assert int(vals["accepted_trajectories"]) == 1
    assert sum(m.kind == SafetyEvent.REJECTED_INPUT for m in events.messages) == expected
    joints.clear()
    later = joints.wait_for(count=20, timeout=10)
    assert all(np.allclose(m.position, home, atol=1e-12) for m in later)
    assert all(p.alive() for p in g.processes)


def test_the_arm_stops_for_a_hand_on_its_path_and_resumes_when_it_leaves(ros_graph):
    g = ros_graph
    events = g.collect("/safety/events", SafetyEvent, qos=reliable(100))
    joints = g.collect("/joint_states", JointState, qos=reliable(1000))
    start_world(g, "-p", "command_timeout_s:=0.0")   # one long command, no stream
    robot = RobotModel.for_scenario(load_scenario("default"))
    target = robot.home + np.array([0.0, 0.6, -0.6, 0.0, 0.0, 0.0])
    stream = HandStream(g, robot.fk_ee(target))        # the hand where the TCP is going
    try:
        time.sleep(0.3)
        g.publisher("/arm_controller/joint_trajectory", JointTrajectory).publish(
            trajectory([(target, 1.0)]))
        got = events.wait_for(lambda ms: any(m.kind == SafetyEvent.PROTECTIVE_STOP for m in ms),
                              timeout=15)
        time.sleep(1.0)
        assert not any(m.kind == SafetyEvent.CONTACT for m in events.messages)
        assert np.allclose(joints.messages[-1].velocity, 0.0)
        assert not np.allclose(joints.messages[-1].position, target, atol=1e-3)
        stop = next(m for m in got if m.kind == SafetyEvent.PROTECTIVE_STOP)
        assert stop.agent_b == "human" and stop.distance > 0.0
        stream.point = np.array([1.2, 0.15, 0.9])      # the hand goes back to its rest point
        events.wait_for(lambda ms: any(m.kind == SafetyEvent.RESUME for m in ms), timeout=15)
        joints.wait_for(lambda ms: np.allclose(ms[-1].position, target, atol=1e-3), timeout=15)
        assert not any(m.kind == SafetyEvent.CONTACT for m in events.messages)
    finally:
        stream.stop()


@pytest.mark.realtime
def test_dead_man_stops_the_arm_when_the_command_stream_stops(ros_graph):
    g = ros_graph
    events = g.collect("/safety/events", SafetyEvent, qos=reliable(100))
    joints = g.collect("/joint_states", JointState, qos=reliable(2000))
    # the dead-man alone (default command_timeout_s 0.2); at full speed the separation
    # monitor would slow the arm for the hand at its rest point
    start_world(g, "-p", "safety_enabled:=false")
    pub = g.publisher("/arm_controller/joint_trajectory", JointTrajectory)
    try:
        joints.wait_for(count=5, timeout=10)
        # stream commands toward wrist_3 = +3.09 at full speed every 0.1 s for 0.7 s
        t_end = time.monotonic() + 0.7
        while time.monotonic() < t_end:
            q = np.asarray(joints.messages[-1].position)
            goal = q.copy()
            goal[5] = math.pi - 0.05
            pub.publish(trajectory([(goal, max((goal[5] - q[5]) / math.pi, 0.05))]))
            t_last = time.monotonic()
            time.sleep(0.1)
        dog = events.wait_for(lambda ms: any(m.kind == SafetyEvent.WATCHDOG for m in ms),
                              timeout=5)
        t_dog = events.stamps[[m.kind for m in dog].index(SafetyEvent.WATCHDOG)]
        rest = joints.wait_for(lambda ms: np.all(np.abs(ms[-1].velocity) < 1e-9)
                               and abs(ms[-1].position[5]) > 0.5, timeout=5)
        i_rest = next(i for i in range(len(rest) - 1, -1, -1)
                      if not np.all(np.abs(rest[i].velocity) < 1e-9)) + 1
        t_rest = joints.stamps[i_rest]
        v = np.array([m.velocity for m in rest])
        v_peak = np.abs(v[:, 5]).max()
        print(f"dead-man: watchdog {t_dog - t_last:.3f} s, at rest {t_rest - t_last:.3f} s "
              f"after the last command, peak {v_peak:.2f} rad/s")
        assert v_peak > 0.9 * math.pi
        assert t_dog - t_last < 0.3
        assert t_rest - t_last < 0.2 + 0.5 + 0.15   # timeout + pi / 2 pi + slack
        # after the watchdog the speed only falls (the unit tests check the limit itself)
        after = np.abs(v[np.asarray(joints.stamps[:len(rest)]) >= t_dog, 5])
        assert np.all(np.diff(after) <= 1e-9)
        assert abs(rest[-1].position[5] - (math.pi - 0.05)) > 0.2, "stopped short of the goal"
        assert not any(m.kind == SafetyEvent.RESUME for m in events.messages)
    finally:
        pass


def test_the_standing_arm_backs_away_from_a_hand_that_walks_into_it(ros_graph):
    """The evasive retreat over DDS: a hand reaching for the point where the standing arm's
    TCP is makes the world move the arm away (a RETREAT event, no contact)."""
    g = ros_graph
    events = g.collect("/safety/events", SafetyEvent, qos=reliable(100))
    joints = g.collect("/joint_states", JointState, qos=reliable(2000))
    diag = g.collect("/diagnostics", DiagnosticArray, qos=reliable(50))
    start_world(g, "-p", "command_timeout_s:=0.0", "-p", "max_hand_age_s:=2.0")
    robot = RobotModel.for_scenario(load_scenario("default"))
    tcp = np.asarray(robot.fk_ee(robot.home), float)
    start = tcp + np.array([0.6, 0.0, 0.0])
    stream = HandStream(g, start)
    try:
        joints.wait_for(count=5, timeout=10)
        time.sleep(0.2)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0:              # 0.5 m/s to the TCP, then it stays
            s = min((time.monotonic() - t0) * 0.5 / 0.6, 1.0)
            stream.point = start + s * (tcp - start)
            time.sleep(0.01)
        got = events.wait_for(lambda ms: any(m.kind == SafetyEvent.RETREAT for m in ms),
                              timeout=5)
        ret = next(m for m in got if m.kind == SafetyEvent.RETREAT)
        assert ret.agent_a == "arm" and ret.agent_b == "human" and ret.distance > 0.0
        joints.wait_for(lambda ms: np.allclose(ms[-1].velocity, 0.0), timeout=10)
        assert not any(m.kind == SafetyEvent.CONTACT for m in events.messages), \
            [m.detail for m in events.messages]
        q = np.asarray(joints.messages[-1].position)
        assert robot.distance_to_sphere(q, tcp, load_scenario("default").hand_radius) > 0.05
        diag.wait_for(lambda ms: int(diag_values(ms).get("retreats", 0)) >= 1, timeout=5)
    finally:
        stream.stop()
