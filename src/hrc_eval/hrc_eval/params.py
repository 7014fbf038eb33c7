"""Parameters and --help of the hrc_eval nodes, declared in one place per node.

No rclpy at module level: `--help` works without ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence


@dataclass(frozen=True)
class Param:
    name: str
    default: Any
    description: str

    @property
    def type(self) -> type:
        return type(self.default)


def help_requested(argv: Sequence[str]) -> bool:
    head = argv[: list(argv).index("--ros-args")] if "--ros-args" in argv else argv
    return any(a in ("-h", "--help") for a in head[1:])


def help_text(package: str, node: str, summary: str, spec: Sequence[Param], topics: str = "") -> str:
    lines = [f"usage: ros2 run {package} {node} [--ros-args -p NAME:=VALUE ... | --params-file FILE]",
             "", summary.strip(), ""]
    if topics:
        lines += [topics.strip(), ""]
    lines.append("parameters:")
    for p in spec:
        lines.append(f"  {p.name} ({p.type.__name__}, default {p.default!r})\n      {p.description}")
    return "\n".join(lines)


def declare(node, spec: Sequence[Param]) -> dict[str, Any]:
    """Declare every parameter with its default; returns the values in effect (coerced)."""
    from rcl_interfaces.msg import ParameterDescriptor

    out = {}
    for p in spec:
        node.declare_parameter(p.name, p.default,
                               ParameterDescriptor(description=p.description, dynamic_typing=True))
        v = node.get_parameter(p.name).value
        t = p.type
        try:
            if t is bool and isinstance(v, str):
                v = v.lower() in ("1", "true", "yes")
            elif t is str and isinstance(v, (list, tuple)):
                v = ",".join(str(x) for x in v)
            out[p.name] = t(v)
        except (TypeError, ValueError) as err:
            raise ValueError(f"parameter {p.name}: expected {t.__name__}, got {v!r}") from err
    return out


def split_list(text: str) -> list[str]:
    """'a, b,c' or "['a', 'b']" -> ['a', 'b', 'c']."""
    text = text.strip().strip("[]")
    return [t.strip().strip("'\"") for t in text.split(",") if t.strip().strip("'\"")]


def init_with_stop_flag(argv) -> dict:
    """rclpy.init without rclpy's signal handlers; SIGINT and SIGTERM set the returned
    {"flag": True}, so a node can finish its work (close a bag, end a replay) and exit."""
    import signal

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = {"flag": False}

    def on_signal(signum, _frame):
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop
