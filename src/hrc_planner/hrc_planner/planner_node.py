"""`ros2 run hrc_planner planner`: every control step, decide and command the UR5e.

Subscribes to /joint_states, /<human>/hand, /<human>/goal_belief and /scene; loads the cached
roadmap (building it, with a log line, when missing or stale); on a timer at the control
period it turns the latest inputs into a `PlannerInput`, asks the chosen planner (DESPOT by
default, or a baseline) for a decision, and publishes it as a JointTrajectory on
/arm_controller/joint_trajectory plus an hrc_msgs/PlannerStatus on /planner/status. When the
joint state, a hand or a goal belief is stale, or no /scene has arrived, it brakes instead (its
fastest stop along the current motion by default); a watchdog timer checks those ages every
20 ms in a thread of its own, so a brake does not wait for the decision being made. Inputs with wrong values (NaN/inf, wrong
lengths, unknown ids, outside the joint limits or the workspace, stamps from the future or the
past, duplicates, out of order) are dropped by hrc_planner.inputs, counted on /diagnostics
(rejected.<input>.<reason>, watchdog.<input>) and logged, throttled.
With `command:=false` it plans and reports but does not command (offline comparison of
planner versions on replayed data).
"""
from __future__ import annotations

import math
import sys
import threading
import time
from pathlib import Path

import numpy as np
import yaml

from hrc_planner.pomdp.decision_rules import HELP as RULES_HELP
from hrc_planner.pomdp.decision_rules import DecisionRules, rule_type

NODE = "planner"
PACKAGE = "hrc_planner"
FRESH_JOINT_STATE_S = 0.12   # a watchdog stop is computed only from a joint state this recent
STOP_LATENCY_S = 0.02        # from sending a stop to the world executing it (assumed)
STOP_DECEL_FRACTION = 0.75   # of the acceleration limit, planned for a watchdog stop
MAX_ALIGN_S = 0.5            # a trajectory is shifted by at most this (its planning + input age)

# name: (type, description); defaults in config/planner.yaml
PARAMS = {
    "scenario": (str, "scenario name or YAML path (must match the world's)"),
    "algorithm": (str, "despot | predict_then_act | greedy | oracle (oracle reads /<human>/true_goal)"),
    "control_period_s": (float, "control step, s"),
    "time_budget_s": (float, "DESPOT wall-time budget per decision, s (0: none; with trials_per_step the first reached ends the search)"),
    "trials_per_step": (int, "DESPOT trial budget per decision (0: none, time_budget_s alone)"),
    "num_scenarios": (int, "DESPOT scenarios K"),
    "search_depth": (int, "DESPOT search depth (steps)"),
    "pruning": (float, "DESPOT pruning constant lambda"),
    **{name: (rule_type(name), text) for name, text in RULES_HELP.items()},   # decision rules
    "num_particles": (int, "particles drawn from the goal belief each step"),
    "discount": (float, "discount factor gamma"),
    "r_goal": (float, "R_goal: reward for taking a can"),
    "r_obs": (float, "R_obs: penalty within D_obs of the table or a can"),
    "r_hum": (float, "R_hum: penalty for a moving arm within D_hum of a hand"),
    "r_sb": (float, "R_SB: penalty of the sudden brake"),
    "r_t": (float, "R_t: penalty per step"),
    "d_hum": (float, "D_hum, m (<= 0: the scenario's)"),
    "d_far": (float, "D_far, m, reactive stop distance of the rollout policy (<= 0: the scenario's)"),
    "lookahead_steps": (int, "control steps of motion per commanded trajectory"),
    "hand_timeout_s": (float, "brake when no valid hand point arrived for this long, s (0: off)"),
    "joint_timeout_s": (float, "brake when no valid joint state arrived for this long, s"),
    "belief_timeout_s": (float, "brake when no valid goal belief arrived for this long, s (0: off)"),
    "watchdog_period_s": (float, "period of the input-age watchdog between control steps, s"),
    "watchdog_stop": (str, "brake on stale input: fastest (all joints together at 0.75 of their acceleration limits, "
                           "along the current motion) | path (the planner's stopping path)"),
    "max_stamp_age_s": (float, "inputs stamped longer ago than this are dropped, s"),
    "max_stamp_future_s": (float, "inputs stamped further ahead than this are dropped, s"),
    "workspace_margin_m": (float, "hand points beyond the table grown by this are dropped, m"),
    "workspace_height_m": (float, "... or higher than this above the table top, m"),
    "log_throttle_s": (float, "s between repeated log lines of one kind"),
    "n_prm": (int, "roadmap size N_PRM"),
    "k": (int, "roadmap neighbours k"),
    "roadmap_seed": (int, "roadmap sampling seed"),
    "cache_dir": (str, "roadmap cache folder ('' : $HRC_CACHE_DIR or ~/.cache/hrc)"),
    "seed": (int, "planner random seed"),
    "command": (bool, "publish trajectories (false: plan and report only)"),
}

TOPICS = """topics:
  subscribes /joint_states (sensor_msgs/JointState), /<human>/hand (geometry_msgs/PointStamped),
             /<human>/goal_belief (hrc_msgs/GoalBelief), /scene (hrc_msgs/Scene, transient local),
             /<human>/true_goal (hrc_msgs/HumanGoal, oracle only)
  publishes  /arm_controller/joint_trajectory (trajectory_msgs/JointTrajectory),
             /planner/status (hrc_msgs/PlannerStatus), /diagnostics (diagnostic_msgs/DiagnosticArray),
             /safety/events (hrc_msgs/SafetyEvent: WATCHDOG when an input goes stale)"""


def config_path() -> Path:
    try:
        from ament_index_python.packages import get_package_share_directory
        p = Path(get_package_share_directory(PACKAGE)) / "config" / f"{NODE}.yaml"
        if p.exists():
            return p
    except Exception:  # noqa: BLE001 - not installed: use the source tree
        pass
    return Path(__file__).resolve().parents[1] / "config" / f"{NODE}.yaml"


def defaults() -> dict:
    data = yaml.safe_load(config_path().read_text()) or {}
    params = (data.get("/**") or {}).get("ros__parameters") or {}
    missing = [n for n in PARAMS if n not in params]
    if missing:
        raise RuntimeError(f"{config_path()} lacks defaults for {missing}")
    return params


def print_help() -> None:
    d = defaults()
    print(f"usage: ros2 run {PACKAGE} {NODE} [--ros-args -p NAME:=VALUE ... | --params-file FILE]\n")
    print(__doc__.split("\n\n", 1)[1].strip() + "\n")
    print(TOPICS + "\n")
    print(f"parameters (defaults from {config_path()}):")
    for name, (typ, desc) in PARAMS.items():
        print(f"  {name} ({typ.__name__}, default {d[name]!r})\n      {desc}")


def build_planner(p: dict, log=print):
    """The planner core for the node's parameters: scenario, roadmap, model, planner."""
    from hrc_planner.despot.solver import DespotConfig
    from hrc_planner.pomdp.hrc_model import HrcModel, ModelParams, RoadmapArrays, Rewards
    from hrc_planner.pomdp.planners import make_planner
    from hrc_prm.roadmap import load_or_build
    from hrc_prm.robot import RobotModel
    from hrc_prm.scenario import load_scenario

    sc = load_scenario(p["scenario"])
    robot = RobotModel.for_scenario(sc)
    roadmap = load_or_build(sc, robot, n_prm=p["n_prm"], k=p["k"], seed=p["roadmap_seed"],
                            cache_dir=p["cache_dir"] or None, log=log)
    d = sc.distances
    rules = DecisionRules.from_mapping(p)
    mp = ModelParams(dt=p["control_period_s"], discount=p["discount"], d_g=d.d_g, d_obs=d.d_obs,
                     d_hum=p["d_hum"] if p["d_hum"] > 0 else d.d_hum,
                     d_far=p["d_far"] if p["d_far"] > 0 else d.d_far,
                     hand_radius=sc.hand_radius,
                     rewards=Rewards(goal=p["r_goal"], obstacle=p["r_obs"], human=p["r_hum"],
                                     brake=p["r_sb"], time=p["r_t"]))
    model = HrcModel(RoadmapArrays.from_roadmap(roadmap, robot, sc),
                     [h.start for h in sc.humans], [h.dropoff for h in sc.humans], mp,
                     **rules.model_options())
    log(f"model kernels ready in {model.warm_up():.1f} s (compiled on the first run, then cached)")
    planner = make_planner(
        p["algorithm"], model, roadmap,
        config=DespotConfig(num_scenarios=p["num_scenarios"], search_depth=p["search_depth"],
                            pruning=p["pruning"], default_fallback=rules.default_fallback),
        time_budget=p["time_budget_s"] or None, max_trials=p["trials_per_step"] or None,
        num_particles=p["num_particles"], seed=p["seed"], lookahead_steps=p["lookahead_steps"])
    return sc, robot, roadmap, model, planner


def main(argv=None) -> int:
    argv = list(sys.argv if argv is None else argv)
    head = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    if any(a in ("-h", "--help") for a in head[1:]):
        print_help()
        return 0

    import rclpy
    from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from builtin_interfaces.msg import Duration
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PointStamped
    from hrc_msgs.msg import GoalBelief, HumanGoal, PlannerStatus, SafetyEvent, Scene
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from hrc_planner import inputs
    from hrc_planner.pomdp.planners import ALGORITHMS, PlannerInput, align_to_now
    from hrc_prm.robot import JOINT_NAMES

    def qos(depth, latched=False):
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)

    class PlannerNode(Node):
        def __init__(self):
            super().__init__(NODE)
            d = defaults()
            self.p = {}
            for name, (typ, desc) in PARAMS.items():
                self.declare_parameter(name, typ(d[name]))
                self.p[name] = typ(self.get_parameter(name).value)
            p = self.p
            if p["watchdog_stop"] not in ("fastest", "path"):
                raise ValueError(f"parameter watchdog_stop={p['watchdog_stop']!r}: fastest or path")
            if p["algorithm"] not in ALGORITHMS:
                raise ValueError(f"parameter algorithm={p['algorithm']!r}: choose one of {ALGORITHMS}")
            self.get_logger().info(f"loading scenario {p['scenario']!r} and its roadmap")
            self.scenario, self.robot, self.roadmap, self.model, self.planner = build_planner(
                p, log=lambda *a, **k: self.get_logger().info(" ".join(str(x) for x in a)))
            self.goal_ids = list(self.roadmap.goal_ids)
            self.goal_index = {g: i for i, g in enumerate(self.goal_ids)}
            self.human_ids = [h.id for h in self.scenario.humans]
            self.q = None
            self.qdot = None
            self.joint_stamp = None
            self.hands = {h: None for h in self.human_ids}
            self.hand_vel = {h: np.zeros(3) for h in self.human_ids}
            self.hand_stamp = {h: None for h in self.human_ids}
            self.beliefs = {h: None for h in self.human_ids}
            self.true_goal = {h: "" for h in self.human_ids}
            self.remaining = set(self.goal_ids)
            self.have_scene = False
            self.box = inputs.workspace_box(self.scenario.table.center, self.scenario.table.size,
                                            p["workspace_margin_m"], p["workspace_height_m"])
            self.can_positions = {c.id: np.asarray(c.position, float) for c in self.scenario.cans}
            # Watchdogs on the age of the last valid message: monotonic wall time, or the node's
            # clock under use_sim_time (a bag replayed at another rate ages inputs in sim time).
            self._sim_time = bool(self.get_parameter("use_sim_time").value)
            self.dogs = {"joint_state": inputs.Watchdog("joint_state", p["joint_timeout_s"])}
            for h in self.human_ids:
                self.dogs[f"hand.{h}"] = inputs.Watchdog(f"hand.{h}", p["hand_timeout_s"])
                self.dogs[f"belief.{h}"] = inputs.Watchdog(f"belief.{h}", p["belief_timeout_s"])
            self.counters = {"decisions": 0, "brakes": 0, "stale_brakes": 0, "watchdog_brakes": 0,
                             "deferred_brakes": 0}
            self.rejections = inputs.Rejections(lambda m: self.get_logger().warning(m),
                                                period=p["log_throttle_s"])
            self._last_log = {}
            self._braking = False     # a stale-input brake was sent and nothing moved since
            self._brake_pending = ""  # a brake waiting for a joint state fresh enough to stop from
            # Two threads: the control step (DESPOT, up to its time budget) in one, the inputs,
            # the watchdog and diagnostics in the other, so inputs keep being taken and the
            # watchdog can brake while a decision is being made. The lock orders the two
            # threads' commands: a decision made from inputs that went stale meanwhile is
            # dropped, never sent after the brake.
            self._cmd_lock = threading.Lock()
            cb_inputs = MutuallyExclusiveCallbackGroup()
            cb_plan = MutuallyExclusiveCallbackGroup()
            self.pub_traj = self.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", qos(10))
            self.pub_status = self.create_publisher(PlannerStatus, "/planner/status", qos(10))
            self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos(10))
            self.pub_events = self.create_publisher(SafetyEvent, "/safety/events", qos(100))
            self.create_subscription(JointState, "/joint_states",
                                     self.guarded("joint_state", self.on_joints), qos(10),
                                     callback_group=cb_inputs)
            self.create_subscription(Scene, "/scene", self.guarded("scene", self.on_scene),
                                     qos(1, latched=True), callback_group=cb_inputs)
            for h in self.human_ids:
                self.create_subscription(PointStamped, f"/{h}/hand",
                                         self.guarded("hand", lambda m, h=h: self.on_hand(h, m)), qos(10),
                                         callback_group=cb_inputs)
                self.create_subscription(GoalBelief, f"/{h}/goal_belief",
                                         self.guarded("goal_belief", lambda m, h=h: self.on_belief(h, m)),
                                         qos(10), callback_group=cb_inputs)
                if p["algorithm"] == "oracle":
                    self.create_subscription(HumanGoal, f"/{h}/true_goal",
                                             lambda m, h=h: self.true_goal.__setitem__(h, m.goal_id), qos(10),
                                             callback_group=cb_inputs)
            self.timer = self.create_timer(p["control_period_s"], self.tick, callback_group=cb_plan)
            self.diag_timer = self.create_timer(1.0, self.publish_diagnostics, callback_group=cb_inputs)
            self.watchdog_timer = self.create_timer(max(p["watchdog_period_s"], 0.005), self.on_watchdog,
                                                    callback_group=cb_inputs)
            self.get_logger().info(
                f"planner: {p['algorithm']}, {len(self.roadmap.nodes)} roadmap nodes, "
                f"{len(self.goal_ids)} cans, humans {self.human_ids}, period {p['control_period_s']} s")

        # -- inputs ------------------------------------------------------------------------
        def warn(self, key, msg, period=None):
            now = time.monotonic()
            if now - self._last_log.get(key, -1e9) >= (self.p["log_throttle_s"] if period is None else period):
                self._last_log[key] = now
                self.get_logger().warning(f"{msg} (counted: {self.counters[key]})" if key in self.counters else msg)

        def now_s(self):
            return self.get_clock().now().nanoseconds * 1e-9

        def watch_now(self):
            """The watchdogs' clock: the node's clock under use_sim_time, else monotonic."""
            return self.now_s() if self._sim_time else time.monotonic()

        @staticmethod
        def stamp_s(stamp):
            return stamp.sec + 1e-9 * stamp.nanosec

        def on_joints(self, msg):
            p = self.p
            res = inputs.check_joint_state(
                msg.name, msg.position, msg.velocity, self.stamp_s(msg.header.stamp), self.now_s(),
                JOINT_NAMES, self.robot.joint_lower, self.robot.joint_upper, self.joint_stamp,
                p["max_stamp_age_s"], p["max_stamp_future_s"])
            if res.reason is not None:
                self.rejections.reject("joint_state", res.reason, res.detail)
                return
            t = self.stamp_s(msg.header.stamp)
            self.q, self.qdot = res.q, res.qdot
            self.joint_stamp = t
            self.dogs["joint_state"].feed(self.watch_now())
            if self._brake_pending and not self._braking:
                with self._cmd_lock:
                    reason = self.stale_reason(self.watch_now())
                    if reason:
                        self.brake(reason)
                    else:
                        self._brake_pending = ""

        def on_hand(self, h, msg):
            pt = np.array([msg.point.x, msg.point.y, msg.point.z])
            stamp = self.stamp_s(msg.header.stamp)
            reason, detail = inputs.check_hand(pt, msg.header.frame_id, stamp, self.now_s(), self.box,
                                               self.hand_stamp[h], self.p["max_stamp_age_s"],
                                               self.p["max_stamp_future_s"])
            if reason is not None:
                self.rejections.reject("hand", reason, f"{h}: {detail}")
                return
            last, t_last = self.hands[h], self.hand_stamp[h]
            if last is not None and t_last is not None and stamp - t_last < 0.5:
                # Low-pass: the hand's phase (reach / grasp / carry) is read off this.
                self.hand_vel[h] = 0.7 * self.hand_vel[h] + 0.3 * (pt - last) / (stamp - t_last)
            self.hands[h] = pt
            self.hand_stamp[h] = stamp
            self.dogs[f"hand.{h}"].feed(self.watch_now())

        def on_belief(self, h, msg):
            reason, detail, b = inputs.check_belief(
                msg.goal_ids, msg.probabilities, self.goal_index, msg.human_id, h,
                self.stamp_s(msg.header.stamp), self.now_s(), self.p["max_stamp_age_s"],
                self.p["max_stamp_future_s"])
            if reason is not None:
                self.rejections.reject("goal_belief", reason, f"{h}: {detail}")
                return
            self.beliefs[h] = b
            self.dogs[f"belief.{h}"].feed(self.watch_now())

        def on_scene(self, msg):
            objs = [inputs.SceneObjectIn(o.id, (o.position.x, o.position.y, o.position.z),
                                         o.radius, o.height) for o in msg.objects]
            reason, detail, ids = inputs.check_scene(objs, self.can_positions, msg.scenario,
                                                     self.scenario.name, msg.header.frame_id)
            if reason is not None:
                self.rejections.reject("scene", reason, detail)
                return
            self.remaining = ids
            self.have_scene = True

        # -- watchdogs ----------------------------------------------------------------------
        def stale_reason(self, now):
            """Why the planner must not move now ('' when every input is fresh); also counts
            each watchdog's firing (fresh -> stale) with a throttled log line and an event."""
            for name, dog in self.dogs.items():
                edge = dog.update(now)
                if edge == "fired":
                    detail = f"no valid {name} for {dog.age(now):.3f} s > {dog.timeout:g} s: braking"
                    self.rejections.fire(name, detail)
                    self.safety_event(SafetyEvent.WATCHDOG, name, detail)
                elif edge == "recovered" and dog.fired:
                    self.warn(f"recovered.{name}", f"watchdog {name}: input back after "
                                                   f"{dog.fired} firing(s)")
            parts = []
            if self.q is None or self.dogs["joint_state"].stale:
                parts.append("stale joint state")
            if not self.have_scene:
                parts.append("no scene")
            hands = [h for h in self.human_ids if self.dogs[f"hand.{h}"].stale]
            if hands:
                parts.append(f"stale hand {','.join(hands)}")
            beliefs = [h for h in self.human_ids if self.dogs[f"belief.{h}"].stale]
            if beliefs:
                parts.append(f"stale belief {','.join(beliefs)}")
            return "; ".join(parts)

        def on_watchdog(self):
            """Every watchdog_period_s, also while a decision is being made: brake at once
            when an input is stale."""
            with self._cmd_lock:
                reason = self.stale_reason(self.watch_now())
                if reason and not self._braking and not self._brake_pending:
                    self.counters["watchdog_brakes"] += 1
                    self.brake(reason)

        def brake(self, reason):
            """The stopping path along the current motion, sent once per stale spell: sending
            it again each step from a slightly old joint state would pull the stopping arm
            back and forth. Nothing is sent before the first joint state."""
            remaining = np.array([g in self.remaining for g in self.goal_ids])
            if self.q is not None and not self._braking \
                    and self.now_s() - (self.joint_stamp or 0.0) > FRESH_JOINT_STATE_S:
                # The last joint state is too old to stop from (this process or the world
                # stalled): a stop computed from it could send the arm back to where it was.
                # Brake from the next joint state instead (on_joints).
                if not self._brake_pending:
                    self.counters["deferred_brakes"] += 1
                    self.warn("deferred_brakes", f"braking on the next joint state ({reason}): "
                                                 f"the last one is too old to stop from")
                self._brake_pending = reason
            elif self.q is not None and not self._braking:
                self._brake_pending = ""
                self.counters["stale_brakes"] += 1
                self.warn("stale_brakes", f"braking: {reason}")
                if self.p["watchdog_stop"] == "fastest":
                    # from where the arm will be when the world takes the command: the joint
                    # state is up to FRESH_JOINT_STATE_S old, delivery and the world's next
                    # step take a few ms more (carried forward at the measured speed: an
                    # acceleration measured from two joint states is too noisy to extrapolate
                    # with). The planned deceleration (STOP_DECEL_FRACTION of the limit) leaves
                    # the world room for what this misses, so the arm does not overshoot the
                    # stop and come back.
                    age = self.now_s() - (self.joint_stamp or 0.0)
                    lag = STOP_LATENCY_S + min(max(age, 0.0), FRESH_JOINT_STATE_S)
                    q_stop, t_stop = inputs.stopping_point(
                        self.q, self.qdot, self.robot.acceleration_limits, self.robot.joint_lower,
                        self.robot.joint_upper, horizon=lag, decel_fraction=STOP_DECEL_FRACTION)
                    self.command([q_stop], [t_stop])
                else:
                    hands = [self.hands[h] if self.hands[h] is not None else np.full(3, 1e3)
                             for h in self.human_ids]
                    dec = self.planner.stop(PlannerInput(self.q.copy(), hands, remaining,
                                                         [remaining.astype(float)] * len(hands),
                                                         qdot=self.qdot), reason)
                    self.command(dec.waypoints, dec.times)
                self._braking = True
            self.status("brake", "", -1, 0.0, {}, reason)

        def safety_event(self, kind, what, detail):
            ev = SafetyEvent()
            ev.header.stamp = self.get_clock().now().to_msg()
            ev.header.frame_id = "world"
            ev.kind = int(kind)
            ev.agent_a = "planner"
            ev.agent_b = what
            ev.distance = math.nan
            ev.detail = detail
            self.pub_events.publish(ev)

        # -- the control step ---------------------------------------------------------------
        def tick(self):
            try:
                self._tick()
            except Exception as err:  # noqa: BLE001 - never die on odd input: count, log, brake
                self.rejections.reject("internal", type(err).__name__,
                                       f"control step failed: {err}; braking")
                with self._cmd_lock:
                    self._braking = False
                    try:
                        self.brake(f"internal error {type(err).__name__}")
                    except Exception:  # noqa: BLE001
                        pass

        def guarded(self, source, fn):
            """A subscription callback that counts and logs an unexpected error, never dies."""
            def cb(msg):
                try:
                    fn(msg)
                except Exception as err:  # noqa: BLE001
                    self.rejections.reject(source, "internal_error", f"{type(err).__name__}: {err}")
            return cb

        def _tick(self):
            with self._cmd_lock:
                reason = self.stale_reason(self.watch_now())
                if reason:
                    self.brake(reason)
                    return
            remaining = np.array([g in self.remaining for g in self.goal_ids])
            probs = [self.beliefs[h] if self.beliefs[h] is not None else remaining.astype(float)
                     for h in self.human_ids]
            true_goals = [self.goal_index.get(self.true_goal[h], -1) for h in self.human_ids]
            planned_at = self.joint_stamp if self.joint_stamp else self.now_s()
            inp = PlannerInput(self.q.copy(), [self.hands[h] for h in self.human_ids],
                               remaining, probs, true_goals, qdot=self.qdot,
                               hand_velocities=[self.hand_vel[h] for h in self.human_ids])
            dec = self.planner.decide(inp)
            self.counters["decisions"] += 1
            if dec.kind == "brake":
                self.counters["brakes"] += 1
            with self._cmd_lock:
                reason = self.stale_reason(self.watch_now())
                if reason:      # an input went stale while deciding: the decision is void
                    self.brake(reason)
                    return
                # the trajectory from the joint state it was planned from, as from now
                late = min(self.now_s() - planned_at, MAX_ALIGN_S)
                self.command(*align_to_now(dec.waypoints, dec.times, late))
                self._braking = False
                self._brake_pending = ""
            target = self.goal_ids[dec.target] if dec.target >= 0 else ""
            self.status(dec.kind, target, -1, dec.planning_time_s, dec.stats, dec.stats.get("reason", ""))

        def command(self, waypoints, times):
            if not self.p["command"]:
                return
            msg = JointTrajectory()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.joint_names = list(JOINT_NAMES)
            for q, t in zip(waypoints, times):
                pt = JointTrajectoryPoint()
                pt.positions = [float(x) for x in q]
                pt.time_from_start = Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))
                msg.points.append(pt)
            self.pub_traj.publish(msg)

        def status(self, action, target, node, planning_time, stats, reason):
            msg = PlannerStatus()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = "world"
            msg.algorithm = self.p["algorithm"]
            msg.action = action
            msg.target_id = target
            msg.target_node = int(node)
            msg.planning_time_s = float(planning_time)
            msg.trials = int(stats.get("trials", 0))
            msg.scenarios = int(stats.get("scenarios", 0))
            msg.tree_nodes = int(stats.get("tree_nodes", 0))
            msg.tree_depth = int(stats.get("tree_depth", 0))
            msg.root_lower = float(stats.get("root_lower", 0.0))
            msg.root_upper = float(stats.get("root_upper", 0.0))
            msg.reason = reason
            self.pub_status.publish(msg)

        def publish_diagnostics(self):
            arr = DiagnosticArray()
            arr.header.stamp = self.get_clock().now().to_msg()
            st = DiagnosticStatus(name="hrc_planner/planner", hardware_id="ur5e")
            rej = self.rejections
            now = self.watch_now()
            stale = [n for n, d in self.dogs.items() if d.is_stale(now)]
            st.level = DiagnosticStatus.WARN if rej.rejected_total or stale else DiagnosticStatus.OK
            st.message = (f"stale: {', '.join(stale)}" if stale else
                          f"{rej.rejected_total} inputs rejected" if rej.rejected_total else "ok")
            values = dict(self.counters)
            values.update(rej.values())
            values["have_scene"] = self.have_scene
            for n, d in self.dogs.items():
                values[f"age.{n}"] = f"{d.age(now):.3f}" if math.isfinite(d.age(now)) else "never"
                values[f"max_gap.{n}"] = f"{d.max_gap:.3f}"
            st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
            arr.status = [st]
            self.pub_diag.publish(arr)

    rclpy.init(args=argv)
    node = None
    code = 0
    try:
        node = PlannerNode()
        # The input thread must not wait the default 5 ms for the GIL behind DESPOT at every
        # message (200 a second): it would fall behind and the watchdog would see old data.
        sys.setswitchinterval(0.001)
        executor = MultiThreadedExecutor(num_threads=2)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as err:  # noqa: BLE001 - a startup error is a clear exit 1
        print(f"[{NODE}] error: {err}", file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
