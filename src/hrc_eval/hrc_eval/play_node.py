"""`play`: replays a bag (what `ros2 bag play` does) with the original timing.

Publishes every message of the selected topics as its recorded CDR bytes, at the recorded
log times scaled by `rate`, each topic with the QoS its publishers offered (from the bag's
channel metadata: reliability and durability; a deep KEEP_LAST history so bursts at 500 Hz
are not dropped). Options: topic filter, remapping, start offset, loop, /clock. Exits when
the bag is done (after the reliable publishers' messages are acknowledged) or on SIGINT/SIGTERM.
The bag may be given as the first argument (`play BAG`) or as the `bag` parameter.
"""
from __future__ import annotations

import sys
import time

from hrc_eval.params import Param, declare, help_requested, help_text, init_with_stop_flag, split_list

PACKAGE = "hrc_eval"
NODE = "play"
SPEC = [
    Param("bag", "", "bag directory or .mcap file (or give it as the first argument)"),
    Param("rate", 1.0, "playback rate factor (2 = twice as fast)"),
    Param("topics", "", "comma-separated topics to play ('' and regex '' = all)"),
    Param("regex", "", "also play topics matching this Python regular expression"),
    Param("exclude", "", "never play topics matching this regular expression"),
    Param("remap", "", "comma-separated FROM:=TO topic renames, e.g. /human/hand:=/replay/hand"),
    Param("start_offset_s", 0.0, "skip this many seconds from the bag's start"),
    Param("loop", False, "play again from the start when done (until SIGINT)"),
    Param("clock_hz", 0.0, "publish /clock (bag time) at this rate during playback (0 = off)"),
    Param("wait_for_subscribers", 0, "before playing, wait until every played topic has this many subscribers"),
    Param("wait_timeout_s", 10.0, "give up waiting for subscribers after this long (then play anyway)"),
    Param("delay_s", 0.0, "s to wait after creating the publishers, before the first message"),
    Param("depth", 1000, "publisher history depth (KEEP_LAST)"),
]
TOPICS = """publishes: every selected topic of the bag (remapped), its recorded type and QoS;
           /clock (rosgraph_msgs/Clock) when clock_hz > 0"""


def parse_remap(text: str) -> dict[str, str]:
    out = {}
    for item in split_list(text):
        if ":=" not in item:
            raise ValueError(f"remap entry {item!r} is not FROM:=TO")
        a, b = item.split(":=", 1)
        out[a.strip()] = b.strip()
    return out


def positional_bag(argv) -> str:
    head = argv[1: argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    pos = [a for a in head if not a.startswith("-")]
    return pos[0] if pos else ""


class Player:
    """The playback loop; `node` only provides publishers."""

    def __init__(self, node, p: dict, bag_arg: str, stop: dict):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from hrc_eval.bag import BagReader, topic_matcher
        from hrc_eval.record_node import message_class

        self.node, self.p, self.stop = node, p, stop
        path = p["bag"] or bag_arg
        if not path:
            raise ValueError("no bag given: play BAG, or -p bag:=PATH")
        self.reader = BagReader(path)
        if self.reader.truncated:
            node.get_logger().warning(f"{path} is truncated ({'; '.join(self.reader.errors)}); "
                                      f"playing its readable part")
        match = topic_matcher(split_list(p["topics"]), p["regex"], p["exclude"])
        remap = parse_remap(p["remap"])
        self.pubs = {}
        for name, info in self.reader.topics.items():
            if not match(name) or info.count == 0:
                continue
            try:
                cls = message_class(info.msgtype)
            except (ImportError, AttributeError, ValueError) as err:
                node.get_logger().warning(f"not playing {name}: type {info.msgtype} not available ({err})")
                continue
            offered = info.offered_qos
            rel = ReliabilityPolicy.RELIABLE if not offered or all(q.reliability == 1 for q in offered) \
                else ReliabilityPolicy.BEST_EFFORT
            dur = DurabilityPolicy.TRANSIENT_LOCAL if offered and all(q.durability == 1 for q in offered) \
                else DurabilityPolicy.VOLATILE
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(p["depth"]), reliability=rel,
                             durability=dur)
            out = remap.get(name, name)
            self.pubs[name] = node.create_publisher(cls, out, qos)
            node.get_logger().info(f"playing {name}" + (f" as {out}" if out != name else "")
                                   + f" ({info.msgtype}, {info.count} msgs)")
        self.clock_pub = None
        if p["clock_hz"] > 0:
            from rosgraph_msgs.msg import Clock
            self.clock_pub = node.create_publisher(Clock, "/clock", 10)
        self.msgs = [m for m in self.reader.messages if m.topic in self.pubs]
        if self.msgs:
            t0 = self.reader.start_ns + int(p["start_offset_s"] * 1e9)
            self.msgs = [m for m in self.msgs if m.log_time >= t0]
        self.published = 0

    def wait_for_subscribers(self) -> None:
        n = int(self.p["wait_for_subscribers"])
        if n <= 0:
            return
        deadline = time.monotonic() + float(self.p["wait_timeout_s"])
        while not self.stop["flag"] and time.monotonic() < deadline:
            if all(pub.get_subscription_count() >= n for pub in self.pubs.values()):
                return
            time.sleep(0.02)
        self.node.get_logger().warning("not every topic has its subscribers; playing anyway")

    def publish_clock(self, bag_ns: int) -> None:
        from rosgraph_msgs.msg import Clock
        c = Clock()
        c.clock.sec, c.clock.nanosec = bag_ns // 1_000_000_000, bag_ns % 1_000_000_000
        self.clock_pub.publish(c)

    def play_once(self) -> None:
        if not self.msgs:
            return
        rate = float(self.p["rate"])
        first = self.msgs[0].log_time
        start = time.monotonic()
        clock_period = 1.0 / self.p["clock_hz"] if self.clock_pub else None
        next_clock = start
        for m in self.msgs:
            due = start + (m.log_time - first) * 1e-9 / rate
            while not self.stop["flag"]:
                now = time.monotonic()
                if clock_period and now >= next_clock:
                    self.publish_clock(first + int((now - start) * rate * 1e9))
                    next_clock += clock_period
                wait = due - now
                if wait <= 0:
                    break
                if clock_period:
                    wait = min(wait, max(next_clock - now, 0.0))
                time.sleep(min(wait, 0.05))
            if self.stop["flag"]:
                return
            self.pubs[m.topic].publish(m.data)
            self.published += 1

    def run(self) -> int:
        if self.p["delay_s"] > 0:
            time.sleep(self.p["delay_s"])
        self.wait_for_subscribers()
        if not self.msgs:
            self.node.get_logger().warning("nothing to play (no selected topic has messages)")
        while True:
            self.play_once()
            if not self.p["loop"] or self.stop["flag"] or not self.msgs:
                break
        from rclpy.duration import Duration
        for pub in self.pubs.values():   # let reliable subscribers get the last messages
            try:
                pub.wait_for_all_acked(Duration(seconds=2.0))
            except Exception:  # noqa: BLE001 - best effort publishers have nothing to ack
                pass
        return self.published


def main(argv=None) -> int:
    argv = list(sys.argv if argv is None else argv)
    if help_requested(argv):
        print(help_text(PACKAGE, NODE, __doc__, SPEC, TOPICS).replace(
            "[--ros-args", "[BAG] [--ros-args", 1))
        return 0
    import rclpy

    stop = init_with_stop_flag(argv)
    node = None
    code = 0
    try:
        node = rclpy.create_node(NODE)
        p = declare(node, SPEC)
        player = Player(node, p, positional_bag(argv), stop)
        t0 = time.monotonic()
        n = player.run()
        print(f"[play] published {n} of {len(player.msgs)} messages on {len(player.pubs)} topics "
              f"in {time.monotonic() - t0:.2f} s", flush=True)
    except FileNotFoundError as err:
        print(f"[play] error: {err}", file=sys.stderr)
        code = 2
    except Exception as err:  # noqa: BLE001 - a clear line, not a traceback
        print(f"[play] error: {type(err).__name__}: {err}", file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
