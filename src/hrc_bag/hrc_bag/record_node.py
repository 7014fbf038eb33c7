"""`record`: records ROS topics into a rosbag2 MCAP bag (what `ros2 bag record -s mcap` writes).

Discovers topics and their publishers' QoS every `discovery_period_s`, subscribes to each
selected topic with a matching QoS (best effort if any publisher is, transient local if every
publisher is, as rosbag2 does) and raw CDR delivery, and appends every message straight to
the MCAP file (hrc_bag.bag.BagWriter). Topics that appear later are picked up. SIGINT and
SIGTERM finish the file (summary, footer, metadata.yaml); per-topic counts and publisher
sequence gaps (messages lost before the recorder got them) are logged and written to
`<output>/record_stats.json`.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from rclpy.node import Node

from hrc_bag.bag import BagWriter, TypeRegistry, subscription_qos, topic_matcher
from hrc_common.node_runner import node_main
from hrc_common.params import config_path, declare, load_defaults, load_spec, node_help, spec_path

PACKAGE = "hrc_bag"
NODE = "record"
SPEC = load_spec(spec_path(PACKAGE, NODE, __file__))   # config/{NODE}.spec.yaml
TOPICS = """subscribes: every selected topic, any type, raw CDR (the QoS its publishers offer)
writes:     <output>/<name>_0.mcap, <output>/metadata.yaml, <output>/record_stats.json"""


def qos_from_endpoint(q):
    """rclpy QoSProfile of a discovered publisher -> hrc_bag.bag.QosInfo."""
    from hrc_bag.bag import QosInfo

    def dur(d):
        ns = int(d.nanoseconds)
        return (ns // 1_000_000_000, ns % 1_000_000_000)
    return QosInfo(int(q.history), int(q.depth), int(q.reliability), int(q.durability),
                   dur(q.deadline), dur(q.lifespan), int(q.liveliness),
                   dur(q.liveliness_lease_duration), bool(q.avoid_ros_namespace_conventions))


def to_rclpy_qos(info):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy(info.history), depth=info.depth,
                      reliability=ReliabilityPolicy(info.reliability),
                      durability=DurabilityPolicy(info.durability))


def message_class(msgtype: str):
    import importlib
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/"))




class Recorder(Node):
    def __init__(self):
        super().__init__(NODE)
        self.p = p = declare(self, SPEC, load_defaults(config_path(PACKAGE, NODE, __file__), SPEC))
        out = p["output"] or time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S", time.gmtime())
        self.match = topic_matcher(p["topics"], p["regex"], p["exclude"])
        self.writer = BagWriter(out, TypeRegistry(), chunk_size=int(p["chunk_size"]),
                                compression=p["compression"], overwrite=p["overwrite"],
                                custom_data={"recorder": "hrc_bag record"})
        self.subs = {}
        self.skipped: dict[str, str] = {}
        self.bad: dict[str, int] = {}
        self._last_log: dict[str, float] = {}
        self.t0 = time.monotonic()
        self._last_flush = self._last_status = self.t0
        self.discover()
        self.create_timer(float(p["discovery_period_s"]), self.discover)
        self.create_timer(0.1, self.housekeeping)
        self.get_logger().info(f"recording to {self.writer.dir} "
                               f"({'all topics' if not (p['topics'] or p['regex']) else 'selected topics'})")

    def throttled(self, key: str, text: str, period: float = 5.0) -> None:
        now = time.monotonic()
        if now - self._last_log.get(key, -1e9) >= period:
            self._last_log[key] = now
            self.get_logger().warning(text)

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs:
                rec = self.writer.topics.get(topic)
                if rec is not None:
                    rec.publishers = max(rec.publishers, self.count_publishers(topic))
                continue
            if topic in self.skipped or not self.match(topic) \
                    or (hidden(topic) and not self.p["include_hidden"]):
                continue
            if len(types) != 1:
                self.skipped[topic] = f"several types {types}"
                self.get_logger().warning(f"not recording {topic}: several types {types}")
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue   # subscribers only, so far: wait for a publisher
            try:
                self.subscribe(topic, types[0], infos)
            except Exception as err:  # noqa: BLE001 - one odd topic must not stop recording
                self.skipped[topic] = str(err)
                self.get_logger().error(f"not recording {topic} ({types[0]}): {err}")

    def subscribe(self, topic: str, msgtype: str, infos) -> None:
        offered = [qos_from_endpoint(i.qos_profile) for i in infos]
        th = ""
        try:
            h = infos[0].topic_type_hash
            th = str(h) if h is not None else ""
        except AttributeError:
            pass
        if not th.startswith("RIHS01_"):
            th = ""
        cls = message_class(msgtype)
        self.writer.add_topic(topic, msgtype, offered, th or None)
        qos = to_rclpy_qos(subscription_qos(offered))
        self.subs[topic] = self.create_subscription(
            cls, topic, lambda data, info, t=topic: self.on_message(t, data, info), qos, raw=True)
        self.get_logger().info(
            f"recording {topic} ({msgtype}, {len(infos)} publisher(s), "
            f"{'reliable' if qos.reliability == 1 else 'best effort'}, "
            f"{'transient local' if qos.durability == 1 else 'volatile'})")

    def on_message(self, topic: str, data, info) -> None:
        self.write(topic, data, info)
        # Drain what else is queued on this subscription now: one executor wake-up per
        # message costs more than the write, and is what limits the rate (see README).
        sub = self.subs.get(topic)
        for _ in range(int(self.p["drain_batch"])):
            try:
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, True)
            except Exception:  # noqa: BLE001 - destroyed while draining (shutdown)
                return
            if got is None:
                return
            self.write(topic, got[0], got[1])

    def write(self, topic: str, data, info) -> None:
        try:
            recv = int(info.get("received_timestamp") or 0) or time.time_ns()
            lost = self.writer.write(topic, bytes(data), recv,
                                     int(info.get("source_timestamp") or 0) or recv,
                                     int(info.get("publication_sequence_number") or 0),
                                     publishers=lambda: self.publisher_count(topic))
            if lost:
                self.throttled(f"gap{topic}", f"{topic}: {lost} message(s) lost before the "
                               f"recorder ({self.writer.topics[topic].gaps.gaps} so far)")
        except Exception as err:  # noqa: BLE001 - counted, never a crash
            self.bad[topic] = self.bad.get(topic, 0) + 1
            self.throttled(f"bad{topic}", f"{topic}: message not written ({err}); "
                           f"{self.bad[topic]} so far")

    def publisher_count(self, topic: str) -> int:
        rec = self.writer.topics[topic]
        rec.publishers = max(rec.publishers, self.count_publishers(topic))
        return rec.publishers

    def housekeeping(self) -> None:
        now = time.monotonic()
        if now - self._last_flush >= float(self.p["flush_period_s"]):
            self._last_flush = now
            self.writer.flush()
        if self.p["status_period_s"] > 0 and now - self._last_status >= self.p["status_period_s"]:
            self._last_status = now
            self.get_logger().info(f"{self.writer.message_count} messages on "
                                   f"{len(self.writer.topics)} topics, {self.writer.bytes / 1e6:.1f} MB")
        if self.p["max_duration_s"] > 0 and now - self.t0 >= self.p["max_duration_s"]:
            self.finished = True

    def stats(self) -> dict:
        return {"bag": str(self.writer.dir), "messages": self.writer.message_count,
                "bytes": self.writer.bytes,
                "topics": {t.name: {"type": t.msgtype, "messages": t.count, "lost": t.gaps.gaps,
                                    "lost_exact": t.gaps.exact and t.publishers <= 1,
                                    "publishers": t.publishers, "write_errors": self.bad.get(t.name, 0)}
                           for t in self.writer.topics.values()},
                "skipped": self.skipped}

    def shutdown(self) -> None:
        """Finish the bag (summary, footer, metadata.yaml) and print what it holds."""
        for sub in list(self.subs.values()):
            self.destroy_subscription(sub)
        self.subs.clear()
        self.writer.close()
        st = self.stats()
        (self.writer.dir / "record_stats.json").write_text(json.dumps(st, indent=1))
        lost = sum(t["lost"] for t in st["topics"].values())
        lines = [f"[record] wrote {st['bag']}: {st['messages']} messages, "
                 f"{st['bytes'] / 1e6:.2f} MB, {lost} lost (publisher sequence gaps)"]
        for name, t in sorted(st["topics"].items()):
            lines.append(f"[record]   {name}: {t['messages']}" + (
                f" ({t['lost']} lost{'' if t['lost_exact'] else ', estimated: several publishers'})"
                if t["lost"] else ""))
        print("\n".join(lines), flush=True)



def main(argv=None) -> int:
    # the recorder's raw callbacks take (data, info): the single-threaded executor
    return node_main(Recorder, argv, name=NODE,
                     help_text=node_help(PACKAGE, NODE, __doc__, SPEC, __file__, TOPICS))


if __name__ == "__main__":
    sys.exit(main())
