"""The `human` node: simulated hands (hrc_sim.human) on a timer, following /scene.

Publishes /<human_id>/hand (geometry_msgs/PointStamped, frame world) and
/<human_id>/true_goal (hrc_msgs/HumanGoal, evaluation only) for every simulated human.
The cans still on the table come from /scene (what the world says), the geometry (start,
drop-off, grasp points) from the scenario, so human and world agree on every distance. With
a `reaction` other than oblivious the person also watches the arm on /joint_states
(hrc_sim.reaction, through the robot model the world uses).
"""
from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped
from hrc_msgs.msg import HumanGoal, Scene, TaskStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState

from hrc_common.counters import Throttle
from hrc_common.diagnostics import key_values
from hrc_common.node_runner import node_main
from hrc_common.params import config_path, declare, load_defaults, load_spec, node_help, spec_path
from hrc_common.qos import reliable, sensor_data
from hrc_common.ready import ReadyAnnouncer
from hrc_prm.robot import JOINT_NAMES, RobotModel
from hrc_prm.scenario import load_scenario
from hrc_sim.config import human_params, human_step_s, reaction_params
from hrc_sim.human import humans_for_scenario
from hrc_sim.inputs import arm_joint_positions, stamp_seconds
from hrc_sim.reaction import ArmWatcher

NODE = "human"
PACKAGE = "hrc_sim"
SPEC = load_spec(spec_path(PACKAGE, NODE, __file__))   # config/{NODE}.spec.yaml
TOPICS = """
publishes: /<human_id>/hand (geometry_msgs/PointStamped, frame world, reliable, depth 10)
           /<human_id>/true_goal (hrc_msgs/HumanGoal, reliable + transient local, depth 1)
           /diagnostics (diagnostic_msgs/DiagnosticArray, 1 Hz)
           /hrc/ready (hrc_msgs/NodeReady, transient local: ready once the scene and the
           listeners it waits for are there)
subscribes: /scene (hrc_msgs/Scene, reliable + transient local, depth 1)
            /task_status (hrc_msgs/TaskStatus, transient local; with wait_for_start)
            /joint_states (sensor_msgs/JointState, best effort, depth 10; unless the
            reaction is oblivious): the arm the person reacts to
A /scene of another scenario or frame, with a duplicate, unknown or misplaced can or NaN/inf
is rejected as a whole (the hands keep the last good one), counted as
rejected.scene.<reason> on /diagnostics and logged, throttled.
"""
CAN_POSITION_TOLERANCE = 0.05   # m: a can this far from the scenario's position is not that can


def scene_reason(objects, scenario_cans: dict, scenario: str = "", expected_scenario: str = "",
                 frame_id: str = "", tolerance: float = CAN_POSITION_TOLERANCE):
    """Pure check of a /scene for the simulated human: objects are (id, (x, y, z), radius,
    height); scenario_cans maps can id -> (x, y, z). Returns (reason, detail) or (None, "")."""
    if scenario and expected_scenario and scenario != expected_scenario:
        return "scenario", f"scene of scenario {scenario!r}, this node simulates {expected_scenario!r}"
    if frame_id not in ("", "world"):
        return "wrong_frame", f"frame {frame_id!r}"
    ids = [str(o[0]) for o in objects]
    if len(set(ids)) != len(ids):
        return "duplicate_id", f"duplicate can ids in {ids[:8]}"
    for cid, pos, radius, height in objects:
        vals = [float(v) for v in pos] + [float(radius), float(height)]
        if not all(math.isfinite(v) for v in vals):
            return "non_finite", f"can {cid!r} has NaN/inf"
        if cid not in scenario_cans:
            return "unknown_id", f"can {cid!r} is not in the scenario"
        ref = scenario_cans[cid]
        d = math.dist([float(v) for v in pos], [float(v) for v in ref])
        if d > tolerance:
            return "position_mismatch", f"can {cid!r} {d:.3f} m from its scenario position"
    return None, ""




class HumanNode(Node):
    def __init__(self):
        super().__init__(NODE)
        self.p = p = declare(self, SPEC, load_defaults(config_path(PACKAGE, NODE, __file__), SPEC))
        self.executor_kind = "events"   # the wait set in C++: far cheaper per message
        self.scenario = load_scenario(p["scenario"])
        params = human_params(p, self.scenario)
        self.reaction = reaction_params(p)
        self.crowd = humans_for_scenario(self.scenario, params, seed=p["seed"],
                                         human_ids=[h.strip() for h in p["human_ids"].split(",") if h.strip()] or None,
                                         reaction=self.reaction)
        self.watcher = ArmWatcher(RobotModel.for_scenario(self.scenario)) \
            if self.reaction.enabled else None
        self.arm = None                 # the last ArmView (None until a good /joint_states)
        self.dt = human_step_s(p)
        self._lost_cache: dict = {}
        self.throttle = Throttle(p["log_throttle_s"])
        self.pub_hand = {m.human_id: self.create_publisher(
            PointStamped, f"/{m.human_id}/hand", reliable(10)) for m in self.crowd}
        self.pub_goal = {m.human_id: self.create_publisher(
            HumanGoal, f"/{m.human_id}/true_goal", reliable(1, latched=True))
            for m in self.crowd}
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", reliable(10))
        self.create_subscription(Scene, "/scene", self.on_scene, reliable(1, latched=True))
        self.announcer = ReadyAnnouncer(self, NODE)
        self.world_started = not p["wait_for_start"]
        if p["wait_for_start"]:
            self.create_subscription(TaskStatus, "/task_status", self.on_status,
                                     reliable(1, latched=True))
        self.remaining: list[str] | None = None  # None until the first /scene
        self.counters = {"scenes": 0, "timer_overruns": 0, "joint_states": 0}
        if self.watcher is not None:
            self.create_subscription(JointState, "/joint_states", self.on_joint_states,
                                     sensor_data(10))
        self.can_positions = {c.id: tuple(float(v) for v in c.position)
                              for c in self.scenario.cans}
        self._last_goal = {}
        self._t0 = None
        self._steps = 0
        self._last_diag = 0.0
        self.timer = self.create_timer(self.dt, self.tick)
        self.get_logger().info(
            f"human: {[m.human_id for m in self.crowd]} in scenario {self.scenario.name!r}, "
            f"speed {params.speed} m/s, noise {params.noise} m/sqrt(s), seed {p['seed']}; "
            f"waiting for /scene")

    def _reject(self, topic: str, reason: str, detail: str, consequence: str) -> None:
        """Count a rejected /<topic> message as rejected.<topic>.<reason> and say so, throttled."""
        key = f"rejected.{topic}.{reason}"
        self.counters[key] = self.counters.get(key, 0) + 1
        self.throttle(key, self.get_logger().warning,
                      f"/{topic} rejected ({detail}); {consequence} "
                      f"[{key}: {self.counters[key]} so far]")

    def on_scene(self, msg):
        objs = [(o.id, (o.position.x, o.position.y, o.position.z), o.radius, o.height)
                for o in msg.objects]
        reason, detail = scene_reason(objs, self.can_positions, msg.scenario,
                                      self.scenario.name, msg.header.frame_id)
        if reason is not None:
            self._reject("scene", reason, detail, "the hands keep the last good scene")
            return
        self.counters["scenes"] += 1
        first = self.remaining is None
        self.remaining = [o[0] for o in objs]
        if first:
            self.get_logger().info(f"first /scene: {len(self.remaining)} cans")

    def on_joint_states(self, msg):
        q, err = arm_joint_positions(list(msg.name), list(msg.position), JOINT_NAMES)
        if err is not None:
            self._reject("joint_states", err.field, str(err),
                         "the person sees the arm where it last was")
            return
        self.counters["joint_states"] += 1
        t = stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec) or time.monotonic()
        self.arm = self.watcher.look(q, t)

    def on_status(self, msg):
        if msg.started and not self.world_started:
            self.world_started = True
            self.get_logger().info("the world started the episode")

    def ready(self) -> bool:
        """A scene has arrived and every hand topic has its expected subscribers (so a
        recorder or planner still discovering misses nothing of the first reach): this
        node is ready. The hands start then, or, with wait_for_start, once the world has
        started the episode."""
        if self.remaining is None:
            self.announcer.announce(False, "waiting for /scene")
            return False
        need = int(self.p["wait_for_subscribers"])
        have = min(pub.get_subscription_count() for pub in self.pub_hand.values())
        goal_need = int(self.p["wait_for_goal_subscribers"])
        goal_have = min(pub.get_subscription_count() for pub in self.pub_goal.values())
        if goal_have < goal_need:
            self.throttle("waiting", self.get_logger().info,
                          f"holding the hands: {goal_have} of {goal_need} subscribers on "
                          f"the true_goal topics")
            return False
        belief_need = int(self.p["wait_for_belief_subscribers"])
        if belief_need > 0:   # the belief tracker's topics, published by another node
            belief_have = min(self.count_subscribers(f"/{h}/goal_belief") for h in self.pub_goal)
            if belief_have < belief_need:
                self.throttle("waiting", self.get_logger().info,
                              f"holding the hands: {belief_have} of {belief_need} subscribers "
                              f"on the goal_belief topics")
                return False
        if have < need:
            self.throttle("waiting", self.get_logger().info,
                          f"holding the hands: {have} of {need} subscribers on the hand topics")
            return False
        self.announcer.announce(True, f"{len(self.remaining)} cans, {have} subscribers")
        if not self.world_started:
            return False
        self._t0 = time.monotonic()
        self.get_logger().info(f"starting ({len(self.remaining)} cans, {have} subscribers)")
        return True

    def tick(self):
        if self._t0 is None:
            self.ready()
        if self._t0 is not None:
            due = int((time.monotonic() - self._t0) / self.dt) - self._steps
            if due > self.p["max_catchup_steps"]:
                self.counters["timer_overruns"] += 1
                self._t0 += (due - self.p["max_catchup_steps"]) * self.dt
                due = self.p["max_catchup_steps"]
            for _ in range(max(due, 0)):
                self.crowd.step(self.dt, self.remaining, self.arm)
                self._steps += 1
        stamp = self.get_clock().now().to_msg()
        for m in self.crowd:
            msg = PointStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = "world"
            msg.point.x, msg.point.y, msg.point.z = (float(v) for v in m.position)
            self.pub_hand[m.human_id].publish(msg)
            goal = (m.goal_id or m.carrying, m.phase)
            if self._last_goal.get(m.human_id) != goal:
                self._last_goal[m.human_id] = goal
                g = HumanGoal()
                g.header.stamp = stamp
                g.header.frame_id = "world"
                g.human_id = m.human_id
                g.goal_id = goal[0]
                g.phase = int(m.phase)
                self.pub_goal[m.human_id].publish(g)
        now = time.monotonic()
        if now - self._last_diag >= 1.0:
            self._last_diag = now
            st = DiagnosticStatus()
            st.name = "hrc_sim/human"
            bad = sum(v for k, v in self.counters.items() if k.startswith("rejected."))
            st.level = DiagnosticStatus.WARN if bad else DiagnosticStatus.OK
            st.message = f"{bad} rejected inputs" if bad else "ok"
            vals = dict(self.counters)
            vals["rejected_total"] = bad
            for m in self.crowd:
                vals[f"{m.human_id}.phase"] = m.phase_name
                vals[f"{m.human_id}.collected"] = len(m.collected)
                # what the robot cost this person (hrc_eval's bag evaluation reads them)
                vals[f"{m.human_id}.lost_s"] = round(self._lost(m), 3)
                vals[f"{m.human_id}.waited_s"] = round(m.waited_s, 3)
                vals[f"{m.human_id}.slowed_s"] = round(m.slowed_s, 3)
                vals[f"{m.human_id}.rechosen"] = m.rechosen
                vals[f"{m.human_id}.avoided"] = m.avoided
            st.values = key_values(vals)
            d = DiagnosticArray()
            d.header.stamp = stamp
            d.status = [st]
            self.pub_diag.publish(d)

    def _lost(self, m) -> float:
        """m.time_lost(), recomputed only when a can has reached the drop-off (it replays
        the person alone)."""
        key = (m.human_id, len(m.collected))
        if self._lost_cache.get(m.human_id, (None,))[0] != key:
            self._lost_cache[m.human_id] = (key, m.time_lost(self.dt))
        return self._lost_cache[m.human_id][1]

    def shutdown(self):
        pass


def main(argv=None):
    return node_main(HumanNode, argv, name=NODE,
                     help_text=node_help(PACKAGE, NODE, __doc__, SPEC, __file__, TOPICS))


if __name__ == "__main__":
    sys.exit(main())
