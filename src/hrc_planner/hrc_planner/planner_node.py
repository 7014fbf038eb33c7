"""`ros2 run hrc_planner planner`: every control step, decide and command the UR5e.

Subscribes to /joint_states, /<human>/hand, /<human>/goal_belief and /scene; loads the cached
roadmap (building it, with a log line, when missing or stale); on a timer at the control
period it turns the latest inputs into a `PlannerInput`, asks the chosen planner (DESPOT by
default, or a baseline) for a decision, and publishes it as a JointTrajectory on
/arm_controller/joint_trajectory plus an hrc_msgs/PlannerStatus on /planner/status. When the
hand or the joint state is stale it brakes instead (its stopping path along the current motion).
With `command:=false` it plans and reports but does not command (offline comparison of
planner versions on replayed data).
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml

NODE = "planner"
PACKAGE = "hrc_planner"

# name: (type, description); defaults in config/planner.yaml
PARAMS = {
    "scenario": (str, "scenario name or YAML path (must match the world's)"),
    "algorithm": (str, "despot | predict_then_act | greedy | oracle (oracle reads /<human>/true_goal)"),
    "control_period_s": (float, "control step, s"),
    "time_budget_s": (float, "DESPOT wall-time budget per decision, s (0: use trials_per_step)"),
    "trials_per_step": (int, "DESPOT trial budget per decision (0: use time_budget_s)"),
    "num_scenarios": (int, "DESPOT scenarios K"),
    "search_depth": (int, "DESPOT search depth (steps)"),
    "pruning": (float, "DESPOT pruning constant lambda"),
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
    "hand_timeout_s": (float, "brake when no hand point arrived for this long, s"),
    "joint_timeout_s": (float, "brake when no joint state arrived for this long, s"),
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
             /planner/status (hrc_msgs/PlannerStatus), /diagnostics (diagnostic_msgs/DiagnosticArray)"""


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
    mp = ModelParams(dt=p["control_period_s"], discount=p["discount"], d_g=d.d_g, d_obs=d.d_obs,
                     d_hum=p["d_hum"] if p["d_hum"] > 0 else d.d_hum,
                     d_far=p["d_far"] if p["d_far"] > 0 else d.d_far,
                     hand_radius=sc.hand_radius,
                     rewards=Rewards(goal=p["r_goal"], obstacle=p["r_obs"], human=p["r_hum"],
                                     brake=p["r_sb"], time=p["r_t"]))
    model = HrcModel(RoadmapArrays.from_roadmap(roadmap, robot, sc),
                     [h.start for h in sc.humans], [h.dropoff for h in sc.humans], mp)
    planner = make_planner(
        p["algorithm"], model, roadmap,
        config=DespotConfig(num_scenarios=p["num_scenarios"], search_depth=p["search_depth"],
                            pruning=p["pruning"]),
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
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from builtin_interfaces.msg import Duration
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PointStamped
    from hrc_msgs.msg import GoalBelief, HumanGoal, PlannerStatus, Scene
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from hrc_planner.pomdp.planners import ALGORITHMS, PlannerInput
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
            if p["algorithm"] not in ALGORITHMS:
                raise ValueError(f"parameter algorithm={p['algorithm']!r}: choose one of {ALGORITHMS}")
            self.get_logger().info(f"loading scenario {p['scenario']!r} and its roadmap")
            self.scenario, self.robot, self.roadmap, self.model, self.planner = build_planner(
                p, log=lambda *a, **k: self.get_logger().info(" ".join(str(x) for x in a)))
            self.goal_ids = list(self.roadmap.goal_ids)
            self.goal_index = {g: i for i, g in enumerate(self.goal_ids)}
            self.human_ids = [h.id for h in self.scenario.humans]
            self.joint_index = None
            self.q = None
            self.qdot = None
            self.t_joint = -math.inf
            self.hands = {h: None for h in self.human_ids}
            self.hand_vel = {h: np.zeros(3) for h in self.human_ids}
            self.hand_stamp = {h: None for h in self.human_ids}
            self.t_hand = {h: -math.inf for h in self.human_ids}
            self.beliefs = {h: None for h in self.human_ids}
            self.true_goal = {h: "" for h in self.human_ids}
            self.remaining = set(self.goal_ids)
            self.counters = {"decisions": 0, "brakes": 0, "stale_brakes": 0, "rejected_joint_states": 0,
                             "rejected_hands": 0, "rejected_beliefs": 0, "unknown_can_ids": 0}
            self._last_log = {}
            self.pub_traj = self.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", qos(10))
            self.pub_status = self.create_publisher(PlannerStatus, "/planner/status", qos(10))
            self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos(10))
            self.create_subscription(JointState, "/joint_states", self.on_joints, qos(10))
            self.create_subscription(Scene, "/scene", self.on_scene, qos(1, latched=True))
            for h in self.human_ids:
                self.create_subscription(PointStamped, f"/{h}/hand",
                                         lambda m, h=h: self.on_hand(h, m), qos(10))
                self.create_subscription(GoalBelief, f"/{h}/goal_belief",
                                         lambda m, h=h: self.on_belief(h, m), qos(10))
                if p["algorithm"] == "oracle":
                    self.create_subscription(HumanGoal, f"/{h}/true_goal",
                                             lambda m, h=h: self.true_goal.__setitem__(h, m.goal_id), qos(10))
            self.timer = self.create_timer(p["control_period_s"], self.tick)
            self.diag_timer = self.create_timer(1.0, self.publish_diagnostics)
            self.get_logger().info(
                f"planner: {p['algorithm']}, {len(self.roadmap.nodes)} roadmap nodes, "
                f"{len(self.goal_ids)} cans, humans {self.human_ids}, period {p['control_period_s']} s")

        # -- inputs ------------------------------------------------------------------------
        def warn(self, key, msg, period=2.0):
            now = time.monotonic()
            if now - self._last_log.get(key, -1e9) >= period:
                self._last_log[key] = now
                self.get_logger().warning(f"{msg} (counted: {self.counters.get(key, 0)})")

        def on_joints(self, msg):
            if self.joint_index is None or len(msg.name) != len(self.joint_index):
                try:
                    self.joint_index = [list(msg.name).index(j) for j in JOINT_NAMES]
                except ValueError:
                    self.counters["rejected_joint_states"] += 1
                    self.warn("rejected_joint_states", f"joint state lacks UR5e joints: {list(msg.name)}")
                    self.joint_index = None
                    return
            pos = np.asarray(msg.position, dtype=float)
            if len(pos) != len(msg.name) or not np.all(np.isfinite(pos)):
                self.counters["rejected_joint_states"] += 1
                self.warn("rejected_joint_states", "joint state with NaN/inf or wrong length dropped")
                return
            self.q = pos[self.joint_index]
            vel = np.asarray(msg.velocity, dtype=float)
            self.qdot = vel[self.joint_index] if len(vel) == len(msg.name) and np.all(np.isfinite(vel)) else None
            self.t_joint = time.monotonic()

        def on_hand(self, h, msg):
            p = np.array([msg.point.x, msg.point.y, msg.point.z])
            if not np.all(np.isfinite(p)) or np.any(np.abs(p) > 10.0):
                self.counters["rejected_hands"] += 1
                self.warn("rejected_hands", f"{h}: hand point {p.tolist()} dropped (NaN/inf or outside the workspace)")
                return
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            last, t_last = self.hands[h], self.hand_stamp[h]
            if last is not None and t_last is not None:
                if stamp <= t_last:
                    self.counters["rejected_hands"] += 1
                    self.warn("rejected_hands", f"{h}: hand point stamped {stamp:.3f} not after {t_last:.3f}, dropped")
                    return
                if stamp - t_last < 0.5:
                    # Low-pass: the hand's phase (reach / grasp / carry) is read off this.
                    self.hand_vel[h] = 0.7 * self.hand_vel[h] + 0.3 * (p - last) / (stamp - t_last)
            self.hands[h] = p
            self.hand_stamp[h] = stamp
            self.t_hand[h] = time.monotonic()

        def on_belief(self, h, msg):
            probs = np.asarray(msg.probabilities, dtype=float)
            if len(probs) != len(msg.goal_ids) or not np.all(np.isfinite(probs)) or np.any(probs < 0):
                self.counters["rejected_beliefs"] += 1
                self.warn("rejected_beliefs", f"{h}: malformed goal belief dropped")
                return
            b = np.zeros(len(self.goal_ids))
            for gid, pr in zip(msg.goal_ids, probs):
                if gid in self.goal_index:
                    b[self.goal_index[gid]] = pr
                else:
                    self.counters["unknown_can_ids"] += 1
                    self.warn("unknown_can_ids", f"{h}: belief names unknown can {gid!r}")
            self.beliefs[h] = b

        def on_scene(self, msg):
            ids = {o.id for o in msg.objects}
            unknown = ids - set(self.goal_ids)
            if unknown:
                self.counters["unknown_can_ids"] += len(unknown)
                self.warn("unknown_can_ids", f"scene names cans not in the roadmap: {sorted(unknown)}")
            self.remaining = ids & set(self.goal_ids)

        # -- the control step ---------------------------------------------------------------
        def tick(self):
            now = time.monotonic()
            p = self.p
            reason = ""
            if self.q is None or now - self.t_joint > p["joint_timeout_s"]:
                reason = "stale joint state"
            else:
                stale = [h for h in self.human_ids if now - self.t_hand[h] > p["hand_timeout_s"]]
                if stale:
                    reason = f"stale hand {','.join(stale)}"
            remaining = np.array([g in self.remaining for g in self.goal_ids])
            if reason:
                if self.q is not None:
                    self.counters["stale_brakes"] += 1
                    self.warn("stale_brakes", f"braking: {reason}")
                    hands = [self.hands[h] if self.hands[h] is not None else np.full(3, 1e3)
                             for h in self.human_ids]
                    dec = self.planner.stop(PlannerInput(self.q.copy(), hands, remaining,
                                                         [remaining.astype(float)] * len(hands),
                                                         qdot=self.qdot), reason)
                    self.command(dec.waypoints, dec.times)
                self.status("brake", "", -1, 0.0, {}, reason)
                return
            probs = [self.beliefs[h] if self.beliefs[h] is not None else remaining.astype(float)
                     for h in self.human_ids]
            true_goals = [self.goal_index.get(self.true_goal[h], -1) for h in self.human_ids]
            inp = PlannerInput(self.q.copy(), [self.hands[h] for h in self.human_ids],
                               remaining, probs, true_goals, qdot=self.qdot,
                               hand_velocities=[self.hand_vel[h] for h in self.human_ids])
            dec = self.planner.decide(inp)
            self.counters["decisions"] += 1
            if dec.kind == "brake":
                self.counters["brakes"] += 1
            self.command(dec.waypoints, dec.times)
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
            bad = sum(v for k, v in self.counters.items() if k.startswith(("rejected", "unknown")))
            st.level = DiagnosticStatus.WARN if bad or self.counters["stale_brakes"] else DiagnosticStatus.OK
            st.message = "inputs rejected" if bad else ("braking on stale input" if self.counters["stale_brakes"] else "ok")
            st.values = [KeyValue(key=k, value=str(v)) for k, v in self.counters.items()]
            arr.status = [st]
            self.pub_diag.publish(arr)

    rclpy.init(args=argv)
    node = None
    code = 0
    try:
        node = PlannerNode()
        rclpy.spin(node)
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
