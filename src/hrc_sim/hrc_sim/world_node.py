"""The `world` node: the World core on a timer, translated to and from ROS messages.

Publishes /joint_states (every tick), /scene (latched, on change), /task_status, /safety/events,
/markers and /diagnostics; takes /arm_controller/joint_trajectory and /<human_id>/hand.
All simulation logic lives in hrc_sim.world; this module only converts messages.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Point, PointStamped, Pose, Vector3
from hrc_msgs.msg import NodeReady, SafetyEvent as SafetyEventMsg, Scene, SceneObject, TaskStatus
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from hrc_common.diagnostics import key_values
from hrc_common.node_runner import node_main
from hrc_common.params import config_path, declare, load_defaults, load_spec, node_help, spec_path
from hrc_common.qos import reliable
from hrc_common.ready import READY_TOPIC, ReadyGate, parse_names, ready_qos
from hrc_common.counters import Throttle
from hrc_prm.scenario import load_scenario
from hrc_sim.config import world_params
from hrc_sim.world_episode import trace_line
from hrc_sim.inputs import (StampChecker, StampRules, check_duration, check_hand,
                            check_point_derivatives, stamp_seconds, workspace_box)
from hrc_sim.trajectory import TrajectoryError
from hrc_sim.world import World

NODE = "world"
PACKAGE = "hrc_sim"
SPEC = load_spec(spec_path(PACKAGE, NODE, __file__))   # config/{NODE}.spec.yaml
TOPICS = """
publishes: /joint_states (sensor_msgs/JointState, reliable, depth 10, every tick)
           /scene (hrc_msgs/Scene, reliable + transient local, depth 1, on change)
           /task_status (hrc_msgs/TaskStatus, reliable + transient local, depth 1)
           /safety/events (hrc_msgs/SafetyEvent, reliable, depth 100)
           /markers (visualization_msgs/MarkerArray), /diagnostics (diagnostic_msgs/DiagnosticArray)
subscribes: /arm_controller/joint_trajectory (trajectory_msgs/JointTrajectory, reliable, depth 10)
            /<human_id>/hand (geometry_msgs/PointStamped, reliable, depth 10), e.g. /human/hand
            /hrc/ready (hrc_msgs/NodeReady, transient local; with wait_for_ready)
Until every node in wait_for_ready has said ready, the world publishes the arm at rest, the
scene and /task_status (started: false) but does not step: the episode clock (elapsed_s,
completion_time_s) starts when the graph is ready, not when this process is.
"""



class WorldNode(Node):
    def __init__(self):
        super().__init__(NODE)
        self.p = declare(self, SPEC, load_defaults(config_path(PACKAGE, NODE, __file__), SPEC))
        self.executor_kind = "events"   # the wait set in C++: far cheaper per message
        p = self.p
        self.scenario = load_scenario(p["scenario"])
        self.world = World(self.scenario, params=world_params(p))
        self.traj_stamps = StampChecker(StampRules(p["max_stamp_future_s"], p["max_stamp_age_s"]))
        self.hand_stamps = {h: StampChecker(StampRules(p["max_stamp_future_s"],
                                                       p["max_hand_age_s"]))
                            for h in self.world.human_ids}
        self.workspace = workspace_box(self.scenario, p["workspace_margin"])
        self.throttle = Throttle(p["log_throttle_s"])
        self.pub_joints = self.create_publisher(JointState, "/joint_states", reliable(10))
        self.pub_scene = self.create_publisher(Scene, "/scene", reliable(1, latched=True))
        self.pub_status = self.create_publisher(TaskStatus, "/task_status",
                                                reliable(1, latched=True))
        self.pub_events = self.create_publisher(SafetyEventMsg, "/safety/events",
                                                reliable(100))
        self.pub_markers = self.create_publisher(MarkerArray, "/markers", reliable(2))
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", reliable(10))
        self.create_subscription(JointTrajectory, "/arm_controller/joint_trajectory",
                                 self.on_trajectory, reliable(10))
        for hid in self.world.human_ids:
            self.create_subscription(PointStamped, f"/{hid}/hand",
                                     lambda msg, hid=hid: self.on_hand(hid, msg),
                                     reliable(10))
        self._created = time.monotonic()
        self.ready_wait_s = 0.0
        self.gate = ReadyGate(parse_names(p["wait_for_ready"]))
        self.started = not self.gate.awaited
        if not self.started:
            self.create_subscription(NodeReady, READY_TOPIC, self.on_ready, ready_qos(100))
        self.accepted_trajectories = 0
        self.hand_messages = 0
        self.overruns = 0
        self._t0 = None
        self._steps_base = 0
        self._done_logged = False
        self._last = {"status": 0.0, "markers": 0.0, "diag": 0.0}
        self._trace = None
        if p["trace_path"]:
            Path(p["trace_path"]).parent.mkdir(parents=True, exist_ok=True)
            self._trace = open(p["trace_path"], "w")
            self._trace.write(json.dumps({
                "scenario": self.scenario.name, "scenario_source": str(self.scenario.source),
                "dt": self.world.dt, "joint_names": self.world.joint_names}) + "\n")
        self._next_trace = 0.0
        self.publish_scene()
        self.publish_status()
        self.timer = self.create_timer(1.0 / p["rate_hz"], self.tick)
        self.get_logger().info(
            f"world: scenario {self.scenario.name!r} ({self.world.total} cans, humans "
            f"{self.world.human_ids}), dt {self.world.dt} s, {p['rate_hz']} Hz")

    # -- inputs ----------------------------------------------------------------------
    def on_ready(self, msg):
        if self.started or not self.gate.update(msg.node, msg.ready, msg.detail):
            return
        if self.gate.open:
            self.started = True
            self.ready_wait_s = time.monotonic() - self._created
            self.get_logger().info(f"episode started: {', '.join(self.gate.awaited)} ready")
            self.publish_status()
        else:
            self.get_logger().info(f"waiting for {', '.join(self.gate.waiting())}",
                                   throttle_duration_sec=self.p["log_throttle_s"])

    def now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def on_trajectory(self, msg):
        err = None
        bad = None
        n = len(msg.joint_names)
        names = list(msg.joint_names)
        # the limits in the message's joint order (unknown names: the core rejects them)
        order = [self.world.joint_names.index(j) for j in names
                 if j in self.world.joint_names]
        limits = self.world.velocity_limits[order] if len(order) == n else None
        for k, pt in enumerate(msg.points):
            bad = bad or check_duration(k, pt.time_from_start.sec, pt.time_from_start.nanosec)
            bad = bad or check_point_derivatives(k, n, pt.velocities, pt.accelerations, limits)
        if bad is None:  # last: a message rejected for its content does not advance the order
            bad = self.traj_stamps.check(
                stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec), self.now_s())
        if bad is not None:
            err = TrajectoryError(bad.field, bad.detail)
        if err is not None:  # the core only sees positions: count this one here
            self.world.reject("trajectory", err.field, str(err))
            if self.p["stop_on_reject"]:
                self.world.hold()
        else:
            points = [(list(pt.positions),
                       pt.time_from_start.sec + 1e-9 * pt.time_from_start.nanosec,
                       list(pt.velocities), list(pt.accelerations))
                      for pt in msg.points]
            stamp = stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec)
            start_in = stamp - self.now_s() if stamp > 0 else 0.0
            try:
                self.world.command_trajectory(list(msg.joint_names), points, start_in)
                self.accepted_trajectories += 1
            except TrajectoryError as e:  # counted (and the arm stopped) by the core
                err = e
        if err is not None:
            self.throttle(f"traj.{err.field}", self.get_logger().warning,
                          f"rejected trajectory ({err}); the arm holds still")
            self.flush_events()
            self.publish_diagnostics()

    def on_hand(self, hid, msg):
        pt = (msg.point.x, msg.point.y, msg.point.z)
        bad = check_hand(pt, msg.header.frame_id, self.workspace)
        stamp = stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec)
        if bad is None:
            bad = self.hand_stamps[hid].check(stamp, self.now_s())
        if bad is not None:
            self.world.reject("hand", bad.field, f"{hid}: {bad.detail}")
            self.throttle(f"hand.{bad.field}.{hid}", self.get_logger().warning,
                          f"dropped /{hid}/hand: {bad}")
            self.flush_events()
            self.publish_diagnostics()
            return
        try:
            # the measured time, for the hand's velocity (0 = unstamped: arrival steps)
            self.world.set_hand(hid, pt, stamp=stamp if stamp > 0 else None)
            self.hand_messages += 1
        except ValueError as err:
            self.throttle(f"hand.{hid}", self.get_logger().warning,
                          f"dropped /{hid}/hand: {err}")
            self.flush_events()

    # -- the loop --------------------------------------------------------------------
    def tick(self):
        w = self.world
        if not self.started:   # the graph is not ready: the arm rests, nothing steps
            self.publish_joints()
            now = time.monotonic()
            if now - self._last["status"] >= 1.0 / self.p["status_rate_hz"]:
                self.publish_status()
            if now - self._last["diag"] >= 1.0 / self.p["diagnostics_rate_hz"]:
                self.publish_diagnostics()
            return
        if self._t0 is None:  # the clock starts at the first tick once started
            self._t0 = time.monotonic()
        due = int((time.monotonic() - self._t0) / w.dt) + self._steps_base - w.steps
        if due > self.p["max_catchup_steps"]:
            self.overruns += 1
            self._steps_base -= due - self.p["max_catchup_steps"]
            due = self.p["max_catchup_steps"]
        changed = False
        for _ in range(max(due, 0)):
            res = w.step()
            if res.taken:
                changed = True
                for cid, who in res.taken:
                    self.get_logger().info(f"{cid} taken by {who} at {w.elapsed:.2f} s")
            self.write_trace()
        self.flush_events()
        if due > 0:    # a new state, stamped with its step's time: stamps strictly increase
            self.publish_joints()
        now = time.monotonic()
        if changed:
            self.publish_scene()
        if changed or now - self._last["status"] >= 1.0 / self.p["status_rate_hz"]:
            self.publish_status()
        if self.p["markers_rate_hz"] > 0 and \
                now - self._last["markers"] >= 1.0 / self.p["markers_rate_hz"]:
            self.publish_markers()
        if now - self._last["diag"] >= 1.0 / self.p["diagnostics_rate_hz"]:
            self.publish_diagnostics()
        if w.done and not self._done_logged:
            self._done_logged = True
            self.publish_diagnostics()  # the episode's final counters and minimum, on record
            self.get_logger().info(
                f"done: table cleared in {w.completion_time:.2f} s, by agent "
                f"{w.cans_by_agent()}, min separation {w.min_separation:.3f} m")
            self.write_summary()

    def write_trace(self):
        w = self.world
        if self._trace is None or w.elapsed + 1e-9 < self._next_trace:
            return
        self._next_trace += 1.0 / self.p["trace_rate_hz"]
        self._trace.write(json.dumps(trace_line(w)) + "\n")
        self._trace.flush()

    # -- outputs ---------------------------------------------------------------------
    def stamp(self):
        return self.get_clock().now().to_msg()

    def state_stamp(self):
        """When the arm's state holds: the time its step was due, which is now unless the
        world runs behind its clock (a stalled process catches up in steps of dt)."""
        now = self.get_clock().now()
        if self._t0 is None:
            return now.to_msg()
        behind = (time.monotonic() - self._t0) - (self.world.steps - self._steps_base) * self.world.dt
        return (now - Duration(nanoseconds=int(max(behind, 0.0) * 1e9))).to_msg()

    def publish_joints(self):
        msg = JointState()
        msg.header.stamp = self.state_stamp()
        msg.name = list(self.world.joint_names)
        msg.position = [float(x) for x in self.world.joint_positions]
        msg.velocity = [float(x) for x in self.world.joint_velocities]
        self.pub_joints.publish(msg)

    def publish_scene(self):
        s, w = self.scenario, self.world
        msg = Scene()
        msg.header.stamp = self.stamp()
        msg.header.frame_id = "world"
        msg.scenario = s.name
        c = [float(x) for x in s.table.center]
        msg.table_pose = Pose()
        msg.table_pose.position = Point(x=c[0], y=c[1], z=c[2])
        msg.table_pose.orientation.w = 1.0
        size = [float(x) for x in s.table.size]
        msg.table_size = Vector3(x=size[0], y=size[1], z=size[2])
        for cid in w.remaining:
            can = s.can(cid)
            pos = [float(x) for x in can.position]
            msg.objects.append(SceneObject(id=cid, position=Point(x=pos[0], y=pos[1], z=pos[2]),
                                           radius=float(can.radius), height=float(can.height)))
        msg.human_ids = list(w.human_ids)
        self.pub_scene.publish(msg)

    def publish_status(self):
        w = self.world
        msg = TaskStatus()
        msg.header.stamp = self.stamp()
        msg.header.frame_id = "world"
        msg.remaining_ids = w.remaining
        msg.taken_ids = [c for c, _ in w.taken]
        msg.taken_by = [a for _, a in w.taken]
        msg.total = w.total
        msg.started = bool(self.started)
        # the episode clock stops when the table is cleared: a tick that caught up several
        # steps on a late timer publishes the done status after them
        msg.elapsed_s = float(w.elapsed if w.completion_time is None else w.completion_time)
        msg.done = w.done
        self.pub_status.publish(msg)
        self._last["status"] = time.monotonic()

    def flush_events(self):
        w = self.world
        start = getattr(self, "_events_sent", 0)
        for ev in w.events[start:]:
            msg = SafetyEventMsg()
            msg.header.stamp = self.stamp()
            msg.header.frame_id = "world"
            msg.kind = int(ev.kind)
            msg.agent_a = ev.agent_a
            msg.agent_b = ev.agent_b
            msg.distance = float(ev.distance)
            msg.detail = ev.detail
            self.pub_events.publish(msg)
            if ev.kind != 5:
                self.throttle(f"event.{ev.kind}.{ev.agent_b}", self.get_logger().warning,
                              f"safety event {ev.as_dict()['kind']}: {ev.agent_a} / "
                              f"{ev.agent_b} at {ev.time:.2f} s ({ev.detail})")
        self._events_sent = len(w.events)

    def publish_markers(self):
        w, s = self.world, self.scenario
        stamp = self.stamp()
        arr = MarkerArray()
        clear = Marker()
        clear.action = Marker.DELETEALL
        arr.markers.append(clear)

        def marker(ns, mid, mtype, pos, scale, rgba):
            m = Marker()
            m.header.frame_id = "world"
            m.header.stamp = stamp
            m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
            m.pose.position = Point(x=float(pos[0]), y=float(pos[1]), z=float(pos[2]))
            m.pose.orientation.w = 1.0
            m.scale = Vector3(x=float(scale[0]), y=float(scale[1]), z=float(scale[2]))
            m.color.r, m.color.g, m.color.b, m.color.a = (float(v) for v in rgba)
            return m

        arr.markers.append(marker("table", 0, Marker.CUBE, s.table.center, s.table.size,
                                  (0.62, 0.47, 0.33, 1.0)))
        for i, cid in enumerate(w.remaining):
            can = s.can(cid)
            centre = np.asarray(can.position, dtype=float) + [0, 0, can.height / 2]
            arr.markers.append(marker("cans", i, Marker.CYLINDER, centre,
                                      (2 * can.radius, 2 * can.radius, can.height),
                                      (0.85, 0.1, 0.1, 1.0)))
        for i, (hid, hp) in enumerate(w.hands.items()):
            d = 2 * w.hand_radius
            arr.markers.append(marker("hands", i, Marker.SPHERE, hp, (d, d, d),
                                      (0.95, 0.75, 0.2, 0.9)))
        arr.markers.append(marker("tcp", 0, Marker.SPHERE, w.tcp_position(),
                                  (0.04, 0.04, 0.04), (0.2, 0.4, 0.9, 1.0)))
        self.pub_markers.publish(arr)
        self._last["markers"] = time.monotonic()

    def counters(self) -> dict:
        w = self.world
        out = {"rejected_total": sum(w.rejected.values())}
        out.update({f"rejected.{k}": v for k, v in sorted(w.rejected.items())})
        out.update({"accepted_trajectories": self.accepted_trajectories,
                    "hand_messages": self.hand_messages,
                    "contacts": w.counts["contact"],
                    "separation_violations": w.counts["separation_violation"],
                    "min_separation_m": f"{w.min_separation:.4f}",
                    "remaining": len(w.remaining), "elapsed_s": f"{w.elapsed:.2f}",
                    "steps": w.steps, "timer_overruns": self.overruns,
                    "safety_enabled": w.safety.params.enabled,
                    "safety_state": w.safety.state,
                    "speed_scale": f"{w._tracker.scale:.3f}",
                    "speed_reductions": w.counts["speed_reduction"],
                    "protective_stops": w.counts["protective_stop"],
                    "resumes": w.counts["resume"],
                    "retreats": w.counts["retreat"],
                    "retreating": bool(w.retreat is not None and w.retreat.active),
                    "deferred_commands": w.deferred_commands,
                    "watchdog": w.counts["watchdog"],
                    "watchdog_tripped": w.watchdog_tripped,
                    "unsynchronised_profiles": w._tracker.fallbacks,
                    "started": self.started})
        return out

    def publish_diagnostics(self):
        w = self.world
        st = DiagnosticStatus()
        st.name = "hrc_sim/world"
        st.hardware_id = self.scenario.name
        bad = sum(w.rejected.values())
        st.level = DiagnosticStatus.WARN if bad else DiagnosticStatus.OK
        st.message = f"{bad} rejected inputs" if bad else "ok"
        st.values = key_values(self.counters())
        msg = DiagnosticArray()
        msg.header.stamp = self.stamp()
        msg.status = [st]
        self.pub_diag.publish(msg)
        self._last["diag"] = time.monotonic()

    def write_summary(self):
        path = self.p["summary_path"]
        if not path:
            return
        data = self.world.summary()
        data["timer_overruns"] = self.overruns
        data["started"] = self.started
        data["ready_wait_s"] = round(self.ready_wait_s, 3)
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(str(path) + ".tmp")
        tmp.write_text(json.dumps(data, indent=2))
        tmp.replace(path)

    def shutdown(self):
        if not self._done_logged:   # the summary written at done is the episode's
            self.write_summary()
        if self._trace is not None:
            self._trace.close()
            self._trace = None
        self.world.close()


def main(argv=None):
    return node_main(WorldNode, argv, name=NODE,
                     help_text=node_help(PACKAGE, NODE, __doc__, SPEC, __file__, TOPICS))


if __name__ == "__main__":
    sys.exit(main())
