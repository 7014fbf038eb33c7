"""Where the planner node's search runs: a worker process (shipped) or a thread.

In the node's own process the search shares the interpreter lock with every callback
(joint states at 100 Hz, hands and beliefs at 50 Hz, the watchdog), and is starved by them.
`ProcessDecider` runs `planner.decide` in a process of its own, built from the same
`PlannerConfig`, and hands each `Decision` back through `on_result` on a receiver thread;
`ThreadDecider` does the same on a thread of the node's process (for comparison). Both take
one request at a time; the node's control loop does not issue another while one is out.
No rclpy.
"""
from __future__ import annotations

import multiprocessing
import signal
import threading
import time
import traceback
from typing import Any, Callable

from hrc_planner.config import PlannerConfig, build_stack

# on_result(seq, decision, error): decision None and error set when the search failed;
# seq None when the worker itself is gone.
ResultCallback = Callable[[Any, Any, str], None]


def _serve(conn, values: dict) -> None:
    """The worker process: build the planner, warm it, then answer requests until 'stop'
    or until the node's end of the pipe closes (the node died)."""
    # The node stops its worker; a SIGINT sent to the whole process group must not
    # interrupt a search with a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        stack = build_stack(PlannerConfig(values), warm_up=False)
        conn.send(("ready", None, stack.model.warm_up()))
        while True:
            msg = conn.recv()
            if msg[0] == "stop":
                break
            _, seq, inp = msg
            try:
                conn.send(("decision", seq, stack.planner.decide(inp)))
            except Exception as err:  # noqa: BLE001 - reported to the node, which brakes
                conn.send(("error", seq, f"{type(err).__name__}: {err}"))
    except (EOFError, BrokenPipeError, ConnectionResetError, KeyboardInterrupt):
        pass
    except Exception as err:  # noqa: BLE001 - a start-up failure, told to the node
        try:
            conn.send(("failed", None, f"{type(err).__name__}: {err}\n{traceback.format_exc()}"))
        except (OSError, ValueError):
            pass


class ProcessDecider:
    """`planner.decide` in a spawned worker process (its own interpreter and GIL)."""

    def __init__(self, cfg: PlannerConfig, on_result: ResultCallback,
                 on_ready: Callable[[float], None] = lambda _s: None):
        ctx = multiprocessing.get_context("spawn")   # never fork a process that runs DDS
        self._conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, cfg.as_dict()), daemon=True,
                                name="planner-search")
        self.proc.start()
        child.close()
        self.on_result, self.on_ready = on_result, on_ready
        self.ready = False
        self.warm_s: float | None = None
        self._send_lock = threading.Lock()
        self._closing = False
        self._rx = threading.Thread(target=self._receive, name="planner-results", daemon=True)
        self._rx.start()

    def submit(self, seq, inp) -> bool:
        """Send one request; False when the worker is gone (the caller brakes)."""
        try:
            with self._send_lock:
                self._conn.send(("decide", seq, inp))
            return True
        except (OSError, ValueError):
            return False

    def _receive(self) -> None:
        while True:
            try:
                kind, seq, payload = self._conn.recv()
            except (EOFError, OSError):
                if not self._closing:
                    self.on_result(None, None, "the search worker exited")
                return
            if kind == "ready":
                self.ready, self.warm_s = True, float(payload)
                self.on_ready(self.warm_s)
            elif kind == "decision":
                self.on_result(seq, payload, "")
            elif kind == "error":
                self.on_result(seq, None, payload)
            elif kind == "failed":
                self.on_result(None, None, f"the search worker failed to start: {payload}")
                return

    def close(self, timeout: float = 2.0) -> None:
        self._closing = True
        try:
            with self._send_lock:
                self._conn.send(("stop", None, None))
        except (OSError, ValueError):
            pass
        self.proc.join(timeout)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(timeout)
        self._conn.close()


class ThreadDecider:
    """`planner.decide` on a thread of the node's process, with a planner of its own (the
    node's control loop keeps another for its stopping paths: the model is not re-entrant)."""

    def __init__(self, cfg: PlannerConfig, on_result: ResultCallback,
                 on_ready: Callable[[float], None] = lambda _s: None):
        self.on_result, self.on_ready = on_result, on_ready
        self.ready = False
        self.warm_s: float | None = None
        self._cfg = cfg
        self._cv = threading.Condition()
        self._queue: list = []
        self._closing = False
        self._thread = threading.Thread(target=self._serve, name="planner-search", daemon=True)
        self._thread.start()

    def submit(self, seq, inp) -> bool:
        with self._cv:
            self._queue.append((seq, inp))
            self._cv.notify()
        return True

    def _serve(self) -> None:
        try:
            stack = build_stack(self._cfg, warm_up=False)
            t0 = time.perf_counter()
            stack.model.warm_up()
            self.ready, self.warm_s = True, time.perf_counter() - t0
            self.on_ready(self.warm_s)
        except Exception as err:  # noqa: BLE001
            self.on_result(None, None, f"the search thread failed to start: {err}")
            return
        while True:
            with self._cv:
                while not self._queue and not self._closing:
                    self._cv.wait()
                if self._closing:
                    return
                seq, inp = self._queue.pop(0)
            try:
                self.on_result(seq, stack.planner.decide(inp), "")
            except Exception as err:  # noqa: BLE001
                self.on_result(seq, None, f"{type(err).__name__}: {err}")

    def close(self, timeout: float = 2.0) -> None:
        with self._cv:
            self._closing = True
            self._cv.notify()
        self._thread.join(timeout)


def make_decider(cfg: PlannerConfig, on_result: ResultCallback,
                 on_ready: Callable[[float], None] = lambda _s: None):
    """The decider named by `cfg.decision_worker`."""
    cls = ProcessDecider if cfg.decision_worker == "process" else ThreadDecider
    return cls(cfg, on_result, on_ready)
