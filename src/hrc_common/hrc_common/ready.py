"""The readiness handshake that starts an episode only when the graph is up.

Every node that takes part says on /hrc/ready (hrc_msgs/NodeReady, transient local) when it
is ready: the human when it has the scene and its listeners, the belief tracker when it
publishes beliefs, the planner when its model is warm and every input is fresh. The world,
told which nodes to wait for, starts its episode clock when all of them are ready and says
so on /task_status (`started`); the human starts moving then. A node started alone waits
for nobody, so `ros2 run` of a single node behaves as before.

`ReadyGate` is the pure part (tested without DDS); `ReadyAnnouncer` and `ready_qos` are the
ROS part, imported lazily.
"""
from __future__ import annotations

from typing import Iterable

READY_TOPIC = "/hrc/ready"


def parse_names(text) -> list[str]:
    """'planner, human' or ['planner', 'human'] -> ['planner', 'human'] (empty: [])."""
    if isinstance(text, (list, tuple)):
        items = [str(t) for t in text]
    else:
        items = str(text).strip().strip("[]").split(",")
    return [t.strip().strip("'\"") for t in items if t.strip().strip("'\"")]


class ReadyGate:
    """Which of the awaited nodes said they are ready; open once all have."""

    def __init__(self, awaited: Iterable[str]):
        self.awaited = list(dict.fromkeys(awaited))
        self.state: dict[str, tuple[bool, str]] = {}

    def update(self, node: str, ready: bool, detail: str = "") -> bool:
        """Take one NodeReady; True when it changed what the gate knows of an awaited node."""
        if node not in self.awaited:
            return False
        new = (bool(ready), str(detail))
        changed = self.state.get(node) != new
        self.state[node] = new
        return changed

    @property
    def open(self) -> bool:
        return all(self.state.get(n, (False, ""))[0] for n in self.awaited)

    def waiting(self) -> list[str]:
        """The awaited nodes not ready yet, each with what it last said."""
        out = []
        for n in self.awaited:
            ready, detail = self.state.get(n, (False, "not heard from"))
            if not ready:
                out.append(f"{n} ({detail})" if detail else n)
        return out


def ready_qos(depth: int = 1):
    """Reliable, transient local: the last word of every node reaches late joiners (readers
    should use a larger depth: all nodes share one topic)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class ReadyAnnouncer:
    """Publishes one node's NodeReady, only when its readiness or detail changes."""

    def __init__(self, node, name: str | None = None):
        from hrc_msgs.msg import NodeReady

        self._msg_type = NodeReady
        self.node = node
        self.name = name or node.get_name()
        self.pub = node.create_publisher(NodeReady, READY_TOPIC, ready_qos(1))
        self.ready = False
        self._last: tuple | None = None

    def announce(self, ready: bool, detail: str = "") -> None:
        if self._last == (bool(ready), detail):
            return
        self._last = (bool(ready), detail)
        first = ready and not self.ready
        self.ready = bool(ready)
        msg = self._msg_type(node=self.name, ready=bool(ready), detail=detail)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
        if first:
            self.node.get_logger().info(f"ready: {detail}" if detail else "ready")
