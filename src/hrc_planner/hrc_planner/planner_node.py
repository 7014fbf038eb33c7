"""`ros2 run hrc_planner planner`: every control step, decide and command the UR5e.

Subscribes to /joint_states, /<human>/hand, /<human>/goal_belief and /scene; builds the
planner of config/planner.yaml (hrc_planner.config: the roadmap from its cache, built when
missing); every control period it asks hrc_planner.control_loop for a command: a brake on
stale or missing input, else a search (DESPOT by default, or a baseline) that runs in a
worker process of its own, whose decision goes out on /arm_controller/joint_trajectory,
timed from the joint state it was planned from, with an hrc_msgs/PlannerStatus on
/planner/status. A watchdog timer checks the inputs' ages between steps, also while a search
runs. Bad inputs are dropped, counted on /diagnostics and logged, throttled.
Started alone it plans as soon as its inputs flow; it says ready on /hrc/ready once its
model is warm and every input is fresh, which is what the world waits for in
scripts/run_stack.sh. With `command:=false` it plans and reports but does not command.
"""
from __future__ import annotations

import json
import math
import sys
import threading
from pathlib import Path

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped
from hrc_msgs.msg import GoalBelief, HumanGoal, PlannerStatus, SafetyEvent, Scene, TaskStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hrc_common.diagnostics import key_values
from hrc_common.node_runner import UsageError, node_main
from hrc_common.params import declare, help_text
from hrc_common.qos import reliable, sensor_data
from hrc_common.ready import ReadyAnnouncer
from hrc_planner import inputs
from hrc_planner.config import (HEADLESS_ONLY, SPEC, PlannerConfig, build_stack, config_path,
                                 defaults)
from hrc_planner.control_loop import Command, ControlLoop, PlanRequest
from hrc_planner.decision_worker import make_decider

NODE = "planner"
PACKAGE = "hrc_planner"
TOPICS = """topics:
  subscribes /joint_states (sensor_msgs/JointState), /<human>/hand (geometry_msgs/PointStamped),
             /<human>/goal_belief (hrc_msgs/GoalBelief), /scene (hrc_msgs/Scene, transient local),
             /task_status (hrc_msgs/TaskStatus: whether the episode runs, for the watchdogs),
             /<human>/true_goal (hrc_msgs/HumanGoal, oracle only)
  publishes  /arm_controller/joint_trajectory (trajectory_msgs/JointTrajectory),
             /planner/status (hrc_msgs/PlannerStatus), /diagnostics (diagnostic_msgs/DiagnosticArray),
             /safety/events (hrc_msgs/SafetyEvent: WATCHDOG when an input goes stale),
             /hrc/ready (hrc_msgs/NodeReady, transient local)"""



def stamp_s(stamp):
    return stamp.sec + 1e-9 * stamp.nanosec


class PlannerNode(Node):
    def __init__(self):
        super().__init__(NODE)
        values = declare(self, SPEC, defaults())
        try:
            cfg = self.cfg = PlannerConfig(values)
        except ValueError as err:
            raise UsageError(str(err)) from err
        if cfg.algorithm in HEADLESS_ONLY:
            raise UsageError(f"algorithm {cfg.algorithm!r} plans from the simulated people's "
                             f"future and runs only headless (run_experiments --algorithms "
                             f"{cfg.algorithm})")
        log = self.get_logger()
        log.info(f"loading scenario {cfg.scenario!r} and its roadmap")
        # The search has a planner of its own; the control loop needs only its inputs.
        self.stack = build_stack(cfg, log=log.info, warm_up=False)
        self.executor_kind = cfg.executor
        # One lock orders every call into the loop: the executor's callbacks and the
        # decider's result thread.
        self.lock = threading.Lock()
        self.loop = ControlLoop(self.stack, log=log.warning, event=self.safety_event)
        self.requests: dict = {}
        self.warm = False
        if cfg.decision_worker == "thread":
            sys.setswitchinterval(0.001)   # the callbacks must not wait 5 ms behind a search
        self.decider = make_decider(cfg, self.on_result, self.on_warm)
        self.ready = ReadyAnnouncer(self, NODE)
        self.pub_traj = self.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", reliable(10))
        self.pub_status = self.create_publisher(PlannerStatus, "/planner/status", reliable(10))
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", reliable(10))
        self.pub_events = self.create_publisher(SafetyEvent, "/safety/events", reliable(100))
        self.create_subscription(JointState, "/joint_states", self.on_joints, sensor_data(10))
        self.create_subscription(Scene, "/scene", self.on_scene, reliable(1, latched=True))
        self.create_subscription(TaskStatus, "/task_status", lambda m: self.call(
            self.loop.on_task_status, m.started), reliable(1, latched=True))
        for h in self.loop.human_ids:
            self.create_subscription(PointStamped, f"/{h}/hand", lambda m, h=h: self.on_hand(h, m), sensor_data(10))
            self.create_subscription(GoalBelief, f"/{h}/goal_belief",
                                     lambda m, h=h: self.on_belief(h, m), sensor_data(10))
            if cfg.algorithm == "oracle":
                self.create_subscription(HumanGoal, f"/{h}/true_goal",
                                         lambda m, h=h: self.call(self.loop.on_true_goal, h, m.goal_id),
                                         reliable(10, latched=True))
        self.create_timer(cfg.control_period_s, self.on_tick)
        self.create_timer(max(cfg.watchdog_period_s, 0.005), lambda: self.call(self.loop.watchdog, self.now()))
        self.create_timer(1.0, self.publish_diagnostics)
        log.info(f"planner: {cfg.algorithm}, {len(self.stack.roadmap.nodes)} roadmap nodes, "
                 f"{len(self.loop.goal_ids)} cans, humans {self.loop.human_ids}, period "
                 f"{cfg.control_period_s} s, search in a {cfg.decision_worker}; warming up")

    def now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def call(self, fn, *args):
        """Run a loop method under the lock; send what it returns; never die on odd input."""
        with self.lock:
            try:
                self.send(fn(*args))
            except Exception as err:  # noqa: BLE001 - counted and logged, the arm brakes
                self.loop.reject_internal(getattr(fn, "__name__", "callback"), err)
                self.loop.braking = False
                self.send(self.loop.brake(f"internal error {type(err).__name__}", self.now()))

    # -- inputs ----------------------------------------------------------------------
    def on_joints(self, m):
        self.call(self.loop.on_joint_state, m.name, m.position, m.velocity, stamp_s(m.header.stamp), self.now())

    def on_hand(self, h, m):
        self.call(self.loop.on_hand, h, (m.point.x, m.point.y, m.point.z), m.header.frame_id,
                  stamp_s(m.header.stamp), self.now())

    def on_belief(self, h, m):
        self.call(self.loop.on_belief, h, m.goal_ids, m.probabilities, m.human_id,
                  stamp_s(m.header.stamp), self.now())

    def on_scene(self, m):
        objs = [inputs.SceneObjectIn(o.id, (o.position.x, o.position.y, o.position.z), o.radius, o.height)
                for o in m.objects]
        self.call(self.loop.on_scene, objs, m.scenario, m.header.frame_id)

    # -- the control step ------------------------------------------------------------
    def on_warm(self, seconds):
        self.get_logger().info(f"search {self.cfg.decision_worker} ready: model kernels in "
                               f"{seconds:.1f} s (compiled on the first run, then cached)")
        self.warm = True

    def on_tick(self):
        self.call(self._tick)

    def _tick(self):
        now = self.now()
        if not self.warm:
            self.ready.announce(False, "warming up the model")
            stale = self.loop.stale_reason(now)
            return self.loop.brake("warming up" + (f"; {stale}" if stale else ""), now)
        ok, detail = self.loop.readiness(now)
        if not self.ready.ready:
            self.ready.announce(ok, f"model warm, {detail}")
        out = self.loop.step(now)
        if isinstance(out, PlanRequest):
            self.requests[out.seq] = out
            if not self.decider.submit(out.seq, out.input):
                return self.loop.abandon(out, "the search worker is gone", now)
            return None
        return out

    def on_result(self, seq, decision, error):
        """From the decider's thread: the decision (or failure) of request `seq`."""
        with self.lock:
            now = self.now()
            req = self.requests.pop(seq, None) if seq is not None else self.loop.in_flight
            if error:
                self.get_logger().error(f"search failed: {error}", throttle_duration_sec=2.0)
                if req is not None:
                    self.send(self.loop.abandon(req, error, now))
                return
            if req is not None:
                self.send(self.loop.complete(req, decision, now))

    def send(self, cmd):
        if not isinstance(cmd, Command):
            return
        if cmd.waypoints is not None and self.cfg.command:
            msg = JointTrajectory()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.joint_names = list(self.loop.joint_names)
            vel = cmd.velocities if cmd.velocities is not None else [[]] * len(cmd.times)
            for q, t, v in zip(cmd.waypoints, cmd.times, vel):
                pt = JointTrajectoryPoint(positions=[float(x) for x in q],
                                          velocities=[float(x) for x in v])
                pt.time_from_start = Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))
                msg.points.append(pt)
            self.pub_traj.publish(msg)
        st = PlannerStatus(algorithm=self.cfg.algorithm, action=cmd.action, reason=cmd.reason,
                           target_id=self.loop.goal_ids[cmd.target] if cmd.target >= 0 else "",
                           target_node=-1, planning_time_s=float(cmd.planning_time_s))
        st.header.stamp, st.header.frame_id = self.get_clock().now().to_msg(), "world"
        for key, typ in (("trials", int), ("scenarios", int), ("tree_nodes", int),
                         ("tree_depth", int), ("root_lower", float), ("root_upper", float)):
            setattr(st, key, typ(cmd.stats.get(key, 0)))
        self.pub_status.publish(st)

    # -- outputs ---------------------------------------------------------------------
    def safety_event(self, what, detail):
        ev = SafetyEvent(kind=int(SafetyEvent.WATCHDOG), agent_a="planner", agent_b=what,
                         distance=math.nan, detail=detail)
        ev.header.stamp, ev.header.frame_id = self.get_clock().now().to_msg(), "world"
        self.pub_events.publish(ev)

    def publish_diagnostics(self):
        with self.lock:
            level, message, values = self.loop.diagnostics(self.now())
        st = DiagnosticStatus(name="hrc_planner/planner", hardware_id="ur5e", message=message,
                              level=DiagnosticStatus.WARN if level == "warn" else DiagnosticStatus.OK)
        st.values = key_values(values)
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)

    def shutdown(self):
        self.decider.close()
        if self.cfg.summary_path:
            with self.lock:
                data = dict(self.loop.summary(), algorithm=self.cfg.algorithm,
                            warm_up_s=self.decider.warm_s, decision_worker=self.cfg.decision_worker)
            path = Path(self.cfg.summary_path)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(data, indent=2) + "\n")



def main(argv=None) -> int:
    return node_main(PlannerNode, argv, name=NODE, help_text=lambda: help_text(
        PACKAGE, NODE, __doc__.split("\n\n", 1)[1], SPEC, defaults(), config_path(), TOPICS))


if __name__ == "__main__":
    sys.exit(main())
