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

from hrc_common.node_runner import UsageError, install_stop_signals
from hrc_common.params import config_path, declare, help_requested, help_text, load_defaults, load_spec, spec_path

PACKAGE = "hrc_bag"
NODE = "play"
SPEC = load_spec(spec_path(PACKAGE, NODE, __file__))   # config/{NODE}.spec.yaml
TOPICS = """publishes: every selected topic of the bag (remapped), its recorded type and QoS;
           /clock (rosgraph_msgs/Clock) when clock_hz > 0"""


def parse_remap(items) -> dict[str, str]:
    out = {}
    for item in items:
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

    def __init__(self, node, p: dict, bag_arg: str, stop):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from hrc_bag.bag import BagReader, topic_matcher
        from hrc_bag.record_node import message_class

        self.node, self.p, self.stop = node, p, stop
        path = p["bag"] or bag_arg
        if not path:
            raise ValueError("no bag given: play BAG, or -p bag:=PATH")
        self.reader = BagReader(path)
        if self.reader.truncated:
            node.get_logger().warning(f"{path} is truncated ({'; '.join(self.reader.errors)}); "
                                      f"playing its readable part")
        match = topic_matcher(p["topics"], p["regex"], p["exclude"])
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
        while not self.stop.is_set() and time.monotonic() < deadline:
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
            while not self.stop.is_set():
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
            if self.stop.is_set():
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
            if not self.p["loop"] or self.stop.is_set() or not self.msgs:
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
    path = config_path(PACKAGE, NODE, __file__)
    if help_requested(argv):
        print(help_text(PACKAGE, NODE, __doc__, SPEC, load_defaults(path, SPEC), path, TOPICS,
                        usage_args="[BAG] "))
        return 0
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    # the playback loop runs in this thread: the process lifecycle of hrc_common.node_runner
    # with that loop in place of the executor's spin
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = install_stop_signals()
    node = None
    code = 0
    try:
        node = rclpy.create_node(NODE)
        p = declare(node, SPEC, load_defaults(path, SPEC))
        player = Player(node, p, positional_bag(argv), stop)
        t0 = time.monotonic()
        n = player.run()
        print(f"[play] published {n} of {len(player.msgs)} messages on {len(player.pubs)} topics "
              f"in {time.monotonic() - t0:.2f} s", flush=True)
    except (FileNotFoundError, UsageError) as err:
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
