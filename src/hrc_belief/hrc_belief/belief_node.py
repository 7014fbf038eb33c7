"""`belief_tracker`: the ROS shell around hrc_belief.goal_inference (one estimator per human).

Messages in, core calls, messages out; nothing else. See `belief_tracker --help`.
"""
from __future__ import annotations

import math
import sys

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped
from hrc_msgs.msg import GoalBelief, Scene
from rclpy.node import Node
from visualization_msgs.msg import Marker, MarkerArray

from hrc_common.diagnostics import key_values
from hrc_common.node_runner import UsageError, node_main
from hrc_common.params import declare
from hrc_common.qos import reliable, sensor_data
from hrc_common.ready import ReadyAnnouncer

from .goal_inference import GoalInference, warm_up
from .hand_filter import HandFilter, workspace_box
from .inputs import ABS_LIMIT_M, MAX_HUMANS, Rejections, check_scene_objects, human_id_reason, table_ok
from .params import SPEC, inference_params, load_defaults, usage


def to_time(t: float) -> Time:
    sec = math.floor(t)
    return Time(sec=int(sec), nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))

class BeliefTrackerNode(Node):
    def __init__(self):
        super().__init__("belief_tracker")
        self.executor_kind = "events"   # the wait set in C++: far cheaper per message
        self.values = declare(self, SPEC, load_defaults())
        g = self.values.__getitem__
        self.human_ids = [str(h) for h in g("human_ids")]
        try:
            self.core_params = inference_params(self.values)
        except ValueError as err:
            raise UsageError(f"parameter hypotheses: {err}") from None
        self.frame_id = str(g("frame_id"))
        self.margin = float(g("workspace_margin_m"))
        self.height = float(g("workspace_height_m"))
        self.goal_height_fraction = float(g("goal_height_fraction"))
        self.throttle = float(g("log_throttle_s"))
        self.max_age, self.max_future = float(g("max_age_s")), float(g("max_future_s"))
        ids = self.human_ids
        self.follow_scene = ids == ["*"]        # humans from /scene's human_ids
        self.human_ids = []
        self.est, self.filters, self.last_rx, self.stale_published, self.pubs = {}, {}, {}, {}, {}
        self.box = None
        self.goal_list: tuple = ([], np.zeros((0, 3)))
        self.bad_scene_objects = 0
        self.core_rejected = 0
        self.rej = Rejections(lambda m: self.get_logger().warning(m), period=self.throttle)
        self.hand_stale: dict[str, bool] = {}
        self.untracked_humans: set[str] = set()
        self.before_scene = 0
        self.have_scene = False
        self.goal_pos: dict[str, np.ndarray] = {}

        belief_qos, hand_qos, scene_qos = reliable(10), sensor_data(10), reliable(1, latched=True)
        self.belief_qos, self.hand_qos = belief_qos, hand_qos
        self.marker_pub = self.create_publisher(MarkerArray, str(g("marker_topic")), 10)
        # Ready (on /hrc/ready) once a belief went out for every tracked human.
        self.announcer = ReadyAnnouncer(self, "belief_tracker")
        self.published: set[str] = set()
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(Scene, "/scene", self.on_scene, scene_qos)
        if not self.follow_scene:
            for h in ids:
                self._add_human(h)
        self.create_timer(1.0 / max(float(g("stale_rate_hz")), 1e-3), self.on_stale_timer)
        self.create_timer(max(float(g("diagnostics_period_s")), 0.05), self.publish_diagnostics)
        warm = warm_up(self.core_params)
        self.get_logger().info(
            f"belief_tracker: humans {'from /scene' if self.follow_scene else self.human_ids}"
            f", {len(self.core_params.hypotheses)} hypotheses, "
            f"stale after {self.core_params.stale_timeout_s:g} s (kernel ready in {warm:.2f} s)")

    def _add_human(self, h: str) -> None:
        """Estimator, input filter, topics for one human (at start, or from /scene)."""
        self.human_ids.append(h)
        est = GoalInference(self.core_params)
        est.set_goals(*self.goal_list)
        self.est[h] = est
        f = HandFilter(self.frame_id, self.max_age, self.max_future, abs_limit=ABS_LIMIT_M)
        f.box_lo, f.box_hi = self.box if self.box else (None, None)
        self.filters[h] = f
        self.last_rx[h] = None        # node-clock time of the last accepted point
        self.stale_published[h] = 0
        self.hand_stale[h] = False
        self.pubs[h] = self.create_publisher(GoalBelief, f"/{h}/goal_belief", self.belief_qos)
        self.create_subscription(PointStamped, f"/{h}/hand",
                                 lambda msg, h=h: self.on_hand(h, msg), self.hand_qos)

    # -- inputs ------------------------------------------------------------------------
    def now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_scene(self, msg) -> None:
        self._guarded("/scene", self._on_scene, msg)

    def _guarded(self, what: str, fn, *args) -> None:
        """Last line of defence: a bug triggered by odd input is logged, never a crash."""
        try:
            fn(*args)
        except Exception as e:  # noqa: BLE001
            self.core_rejected += 1
            self.rej.counts["rejected.internal_error"] = self.core_rejected
            self.get_logger().error(f"{what}: input ignored after an internal error: "
                                    f"{type(e).__name__}: {e} ({self.core_rejected} so far)",
                                    throttle_duration_sec=self.throttle)

    def _on_scene(self, msg) -> None:
        chk = check_scene_objects(
            [(o.id, (o.position.x, o.position.y, o.position.z), o.height) for o in msg.objects],
            self.goal_height_fraction, ABS_LIMIT_M)
        for reason, detail in chk.rejected:      # each bad object is ignored, not the scene
            self.bad_scene_objects += 1
            self.rej.reject("scene", reason, f"ignoring {detail}")
        ids, pos = chk.ids, chk.goals
        tp, ts = msg.table_pose.position, msg.table_size
        center, size = (tp.x, tp.y, tp.z), (ts.x, ts.y, ts.z)
        box = None
        if table_ok(center, size, ABS_LIMIT_M):
            box = workspace_box(center, size, self.margin, self.height)
        else:
            self.rej.reject("scene", "bad_table", f"table pose {center} size {size}: no "
                                                  f"workspace box until a good scene")
        self.box = box
        self.goal_list = (ids, np.array(pos).reshape(-1, 3))
        for h in self.human_ids:
            self.filters[h].box_lo, self.filters[h].box_hi = box if box else (None, None)
            self.est[h].set_goals(*self.goal_list)
        self.goal_pos = dict(zip(ids, (np.array(v) for v in pos)))
        if self.follow_scene:
            for h in msg.human_ids:
                if h in self.est:
                    continue
                why = human_id_reason(h, len(self.est), MAX_HUMANS)
                if why is not None:
                    self.bad_scene_objects += 1
                    self.rej.reject("scene", why, f"not tracking human id {h!r} (not a "
                                                  f"topic name, or over {MAX_HUMANS} humans)")
                    continue
                self._add_human(str(h))
                self.get_logger().info(f"tracking {h} (from /scene)")
        else:
            extra = set(msg.human_ids) - set(self.human_ids) - self.untracked_humans
            if extra:
                self.untracked_humans |= extra
                self.get_logger().warn(f"/scene lists humans {sorted(extra)} that are not "
                                       f"in human_ids {self.human_ids}: not tracked")
        first = not self.have_scene
        self.have_scene = True
        if first:
            self.get_logger().info(f"/scene: {len(ids)} goals ({msg.scenario})")
        for h in self.human_ids:          # the planner should see a removal at once
            if self.est[h].t_last is not None:
                self.publish_belief(h, self.get_clock().now().to_msg(), stale=False)

    def on_hand(self, h: str, msg) -> None:
        self._guarded(f"/{h}/hand", self._on_hand, h, msg)

    def _on_hand(self, h: str, msg) -> None:
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        p = (msg.point.x, msg.point.y, msg.point.z)
        now = self.now_s()
        f = self.filters[h]
        reason = f.check(stamp, p, msg.header.frame_id, now)
        if reason is not None:
            self.rej.reject("hand", reason, f"/{h}/hand: dropped point ({f.dropped_total} "
                                            f"dropped in all)")
            return
        try:
            self.est[h].update(stamp, p)
        except ValueError as e:     # the filter should make this impossible; never crash
            self.core_rejected += 1
            self.rej.counts["rejected.internal_error"] = self.core_rejected
            self.get_logger().error(f"/{h}/hand: core rejected a point: {e} "
                                    f"({self.core_rejected} so far)",
                                    throttle_duration_sec=self.throttle)
            return
        self.last_rx[h] = now
        if not self.have_scene:
            self.before_scene += 1
            self.get_logger().info("waiting for /scene before publishing beliefs",
                                   throttle_duration_sec=self.throttle)
            return
        self.publish_belief(h, msg.header.stamp, stale=False)   # the point's own stamp

    # -- outputs -----------------------------------------------------------------------
    def publish_belief(self, h: str, stamp, stale: bool, probs=None) -> None:
        est = self.est[h]
        msg = GoalBelief()
        msg.header.stamp = stamp
        msg.header.frame_id = self.frame_id
        msg.human_id = h
        msg.goal_ids = list(est.goal_ids)
        msg.probabilities = [float(x) for x in (est.probabilities if probs is None else probs)]
        msg.reach_start = to_time(est.reach_start_t or 0.0)
        msg.points_in_reach = int(est.points_in_reach)
        msg.stale = bool(stale)
        self.pubs[h].publish(msg)
        self.publish_markers(h, msg.goal_ids, msg.probabilities, stale)
        if not self.announcer.ready:
            self.published.add(h)
            if self.human_ids and self.published >= set(self.human_ids):
                self.announcer.announce(True, f"beliefs of {', '.join(self.human_ids)}")

    def publish_markers(self, h: str, ids, probs, stale: bool) -> None:
        arr = MarkerArray()
        ns = f"belief/{h}"
        clear = Marker(ns=ns, action=Marker.DELETEALL)
        clear.header.frame_id = self.frame_id
        arr.markers.append(clear)
        k = self.human_ids.index(h)
        stamp = self.get_clock().now().to_msg()
        for i, (gid, pr) in enumerate(zip(ids, probs)):
            g = self.goal_pos.get(gid)
            if g is None:
                continue
            bar = Marker(ns=ns, id=i, type=Marker.CYLINDER, action=Marker.ADD)
            bar.header.frame_id, bar.header.stamp = self.frame_id, stamp
            hgt = 0.01 + 0.3 * float(pr)
            bar.pose.position.x = float(g[0])
            bar.pose.position.y = float(g[1]) + 0.03 * k
            bar.pose.position.z = float(g[2]) + 0.02 + hgt / 2
            bar.pose.orientation.w = 1.0
            bar.scale.x = bar.scale.y = 0.02
            bar.scale.z = hgt
            bar.color.r, bar.color.g, bar.color.b = float(pr), 0.2, 1.0 - float(pr)
            bar.color.a = 0.4 if stale else 0.9
            arr.markers.append(bar)
        self.marker_pub.publish(arr)

    def on_stale_timer(self) -> None:
        now = self.now_s()
        for h in self.human_ids:
            if self.last_rx[h] is None or not self.have_scene:
                continue
            probs, stale = self.est[h].decayed(now - self.last_rx[h])
            if stale and not self.hand_stale[h]:      # the watchdog fires (once per outage)
                self.rej.fire(f"hand.{h}", f"no hand point for {now - self.last_rx[h]:.2f} s: "
                                           f"the belief decays to the prior")
            elif not stale and self.hand_stale[h]:
                self.get_logger().info(f"/{h}/hand: back, belief follows the hand again",
                                       throttle_duration_sec=self.throttle)
            self.hand_stale[h] = stale
            if stale:
                self.stale_published[h] += 1
                self.publish_belief(h, self.get_clock().now().to_msg(), stale=True,
                                    probs=probs)

    def publish_diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        now = self.now_s()
        for h in self.human_ids:
            f, est = self.filters[h], self.est[h]
            age = None if self.last_rx[h] is None else now - self.last_rx[h]
            stale = age is None or age > self.core_params.stale_timeout_s
            st = DiagnosticStatus(name=f"belief_tracker: {h}", hardware_id=h)
            st.level = DiagnosticStatus.WARN if stale else DiagnosticStatus.OK
            st.message = ("no hand data" if age is None else "hand stale" if stale else "ok")
            values = {"accepted": f.accepted, "dropped_total": f.dropped_total,
                      **{f"dropped_{r}": n for r, n in f.dropped.items()},
                      "stale_beliefs_published": self.stale_published[h],
                      "points_before_scene": self.before_scene,
                      "bad_scene_objects": self.bad_scene_objects,
                      "core_rejected": self.core_rejected,
                      "goals": len(est.goal_ids),
                      "beta_effective": f"{est.beta_effective:.1f}",
                      "model_confidence": f"{est.model_confidence:.3f}",
                      **{f"resets_{r}": n for r, n in est.reset_counts.items()},
                      "hand_age_s": "" if age is None else f"{age:.3f}",
                      **self.rej.values()}
            st.values = key_values(values)
            arr.status.append(st)
        self.diag_pub.publish(arr)



def main(argv=None) -> int:
    return node_main(BeliefTrackerNode, argv, name="belief_tracker", help_text=usage)


if __name__ == "__main__":
    sys.exit(main())
