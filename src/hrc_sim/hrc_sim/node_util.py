"""ROS plumbing shared by the world and human nodes: parameters, --help, QoS, throttled logs.

Each node lists its parameters once (name, type, description); the defaults live in
config/<node>.yaml (`/**: ros__parameters:`) so the file and `--help` never disagree.
Nothing here imports rclpy at module level: `--help` must work without ROS.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import yaml

PACKAGE = "hrc_sim"


@dataclass(frozen=True)
class Param:
    name: str
    type: type   # float, int, bool or str
    description: str


def config_path(node: str) -> Path:
    """config/<node>.yaml: installed share directory first, then the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory
        p = Path(get_package_share_directory(PACKAGE)) / "config" / f"{node}.yaml"
        if p.exists():
            return p
    except Exception:  # noqa: BLE001 - not installed or no ament index: use the source tree
        pass
    return Path(__file__).resolve().parents[1] / "config" / f"{node}.yaml"


def load_defaults(node: str, spec: Sequence[Param]) -> dict[str, Any]:
    """Defaults from config/<node>.yaml; every spec'd parameter must be in the file."""
    data = yaml.safe_load(config_path(node).read_text()) or {}
    params = (data.get("/**") or {}).get("ros__parameters") or {}
    missing = [p.name for p in spec if p.name not in params]
    if missing:
        raise RuntimeError(f"{config_path(node)} lacks defaults for {missing}")
    return {p.name: params[p.name] for p in spec}


def help_requested(argv: Sequence[str]) -> bool:
    ros_args = "--ros-args" in argv
    head = argv[: argv.index("--ros-args")] if ros_args else argv
    return any(a in ("-h", "--help") for a in head[1:])


def print_help(node: str, summary: str, spec: Sequence[Param], topics: str) -> None:
    defaults = load_defaults(node, spec)
    print(f"usage: ros2 run {PACKAGE} {node} [--ros-args -p NAME:=VALUE ... "
          f"| --params-file FILE]\n")
    print(summary.strip() + "\n")
    print(topics.strip() + "\n")
    print(f"parameters (defaults from {config_path(node)}):")
    for p in spec:
        print(f"  {p.name} ({p.type.__name__}, default {defaults[p.name]!r})\n      {p.description}")


def declare(node, spec: Sequence[Param], defaults: dict[str, Any]) -> dict[str, Any]:
    """Declare every parameter with its yaml default; returns the values in effect."""
    from rcl_interfaces.msg import ParameterDescriptor

    values = {}
    for p in spec:
        d = defaults[p.name]
        # dynamic typing: `-p speed:=2` (an int) must not kill a float parameter; coerced below
        desc = ParameterDescriptor(description=p.description, dynamic_typing=True)
        node.declare_parameter(p.name, p.type(d), desc)
        v = node.get_parameter(p.name).value
        try:
            values[p.name] = _coerce(p.type, v)
        except (TypeError, ValueError) as err:
            raise ValueError(f"parameter {p.name}: expected {p.type.__name__}, got {v!r}") from err
    return values


def _coerce(t: type, v: Any) -> Any:
    if t is bool:
        if isinstance(v, str):
            if v.lower() in ("true", "1", "yes"):
                return True
            if v.lower() in ("false", "0", "no"):
                return False
            raise ValueError(v)
        return bool(v)
    if t is int and isinstance(v, float) and not v.is_integer():
        raise ValueError(v)
    return t(v)


class Throttle:
    """At most one log line per key every `period` s, with the count of suppressed ones."""

    def __init__(self, period: float = 2.0, clock: Callable[[], float] = time.monotonic):
        self.period = period
        self.clock = clock
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def __call__(self, key: str, log: Callable[[str], Any], message: str) -> bool:
        now = self.clock()
        if now - self._last.get(key, -1e18) >= self.period:
            n = self._suppressed.pop(key, 0)
            log(message + (f" (+{n} similar suppressed)" if n else ""))
            self._last[key] = now
            return True
        self._suppressed[key] = self._suppressed.get(key, 0) + 1
        return False


def qos_reliable(depth: int = 10, latched: bool = False):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


def spin_node(make_node: Callable[[], Any], argv: Sequence[str] | None = None) -> int:
    """rclpy.init, build, spin until SIGINT/SIGTERM, then close the node's resources."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=list(argv) if argv is not None else sys.argv)
    node = None
    code = 0
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as err:  # noqa: BLE001 - a startup error (bad scenario) is a clear exit 1
        print(f"[{PACKAGE}] error: {err}", file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            try:
                node.shutdown()
            finally:
                node.destroy_node()
        rclpy.try_shutdown()
    return code


def stamp_to_float(stamp) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def diag_values(pairs: dict[str, Any]):
    from diagnostic_msgs.msg import KeyValue
    return [KeyValue(key=str(k), value=str(v)) for k, v in pairs.items()]
