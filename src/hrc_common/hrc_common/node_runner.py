"""One process lifecycle for every hrc node: init, spin, a clean stop, one exit code.

rclpy's own signal handlers shut the context down under a spinning executor, which then
fails ("failed to initialize wait set: the given context is not valid") and leaves timers
publishing into a dead context. Here SIGINT and SIGTERM only end the spin loop; the node's
`shutdown()` hook (flush files, stop workers) runs while the context is still valid, then
the node is destroyed and rclpy shut down, in that order.

Exit codes: 0 after a signal or when the node sets `finished`; 1 on an error (one line on
stderr, no traceback); 2 on a usage error (`UsageError`, e.g. a bad parameter value).
"""
from __future__ import annotations

import signal
import sys
import threading
from typing import Any, Callable, Sequence

SPIN_PERIOD_S = 0.05   # a signal is noticed within this (rcl_wait does not wake for it)


class UsageError(ValueError):
    """A bad parameter or argument: exit code 2 with its message."""


def install_stop_signals() -> threading.Event:
    """SIGINT and SIGTERM set the returned event (instead of raising or shutting down); its
    `signal_name` says which came."""
    stop = threading.Event()
    stop.signal_name = ""

    def on_signal(signum, _frame):
        stop.signal_name = signal.Signals(signum).name
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop


def make_executor(kind: str = "single"):
    """'single' (rclpy's SingleThreadedExecutor) or 'events' (rclpy's EventsExecutor: the
    wait set lives in C++, several times cheaper per message)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor()
    raise UsageError(f"executor {kind!r}: 'single' or 'events'")


def run_node(make_node: Callable[[], Any], argv: Sequence[str] | None = None, *,
             name: str = "node") -> int:
    """Build the node with `make_node()` (after rclpy.init) and spin it until SIGINT/SIGTERM
    or until it sets `node.finished = True`; returns the process exit code. The executor is
    the node's `executor_kind` attribute ('single' when it has none)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    argv = list(sys.argv if argv is None else argv)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = install_stop_signals()
    node = None
    ex = None
    code = 0
    try:
        node = make_node()
        ex = make_executor(getattr(node, "executor_kind", "single"))
        ex.add_node(node)
        while not stop.is_set() and not getattr(node, "finished", False):
            ex.spin_once(timeout_sec=SPIN_PERIOD_S)
        node.get_logger().info(f"shutting down ({stop.signal_name or 'finished'})")
    except UsageError as err:
        print(f"[{name}] error: {err}", file=sys.stderr)
        code = 2
    except Exception as err:  # noqa: BLE001 - one clear line and exit 1, not a traceback
        print(f"[{name}] error: {type(err).__name__}: {err}", file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            hook = getattr(node, "shutdown", None)
            if hook is not None:
                try:
                    hook()
                except Exception as err:  # noqa: BLE001
                    print(f"[{name}] error while shutting down: {type(err).__name__}: {err}",
                          file=sys.stderr)
                    code = code or 1
            if ex is not None:
                try:
                    ex.remove_node(node)
                except Exception:  # noqa: BLE001 - the executor may already be gone
                    pass
            node.destroy_node()
        if ex is not None:
            ex.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
    return code


def node_main(make_node: Callable[[], Any], argv: Sequence[str] | None, *, name: str,
              help_text: Callable[[], str]) -> int:
    """A node's `main`: `--help` (before any --ros-args) prints `help_text()` without starting
    ROS; otherwise `run_node`."""
    from hrc_common.params import help_requested

    argv = list(sys.argv if argv is None else argv)
    if help_requested(argv):
        print(help_text())
        return 0
    return run_node(make_node, argv, name=name)
