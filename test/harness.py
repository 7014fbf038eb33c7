"""Integration-test harness: real processes over DDS, isolated and always cleaned up.

Every `RosGraph` gets its own ROS domain id and localhost-only discovery, so test runs never
see each other (or a stack someone else runs on the machine). The id is reserved with the same
lock files as scripts/run_stack.sh (an exclusive `flock` on ${TMPDIR:-/tmp}/hrc-domains/<id>.lock,
held for the graph's life), so tests and run_stack.sh runs never share a domain. Processes start in their own
process groups and are stopped with SIGINT, then SIGKILL after a timeout, one after another:
Fast DDS sometimes hangs in `destroy_participant` when many participants stop at once
(see ../shared/ENVIRONMENT.md). Waiting is always by deadline, never by fixed sleeps.
"""
from __future__ import annotations

import fcntl
import itertools
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable, Sequence

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
from rclpy.signals import SignalHandlerOptions

REPO_ROOT = Path(__file__).resolve().parents[1]
INSTALL = Path(os.environ.get("HRC_INSTALL_DIR", REPO_ROOT / "install"))

_domain_counter = itertools.count()


DOMAIN_MIN, DOMAIN_MAX = 1, 100   # ids above ~101 collide with ephemeral ports on Linux


def lock_dir() -> Path:
    """Where domain ids are reserved; the same folder scripts/run_stack.sh uses."""
    return Path(os.environ.get("TMPDIR") or "/tmp") / "hrc-domains"


class DomainLock:
    """An exclusive flock on <lock_dir>/<id>.lock for one ROS domain id, held until release().

    The lock lives with the open file: it goes when the process dies, however it dies, so a
    crashed run never leaves an id reserved.
    """

    def __init__(self, domain_id: int, fd: int):
        self.domain_id = domain_id
        self._fd: int | None = fd

    @classmethod
    def try_lock(cls, domain_id: int) -> "DomainLock | None":
        d = lock_dir()
        d.mkdir(parents=True, exist_ok=True)
        fd = os.open(d / f"{domain_id}.lock", os.O_WRONLY | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return None
        return cls(domain_id, fd)

    @classmethod
    def acquire(cls) -> "DomainLock":
        """A free id in [DOMAIN_MIN, DOMAIN_MAX], starting from a per-process offset (so
        concurrent runs rarely probe the same ids), then the next candidates in turn."""
        base = int(os.environ.get("HRC_TEST_DOMAIN_BASE", os.getpid() % 97))
        n = DOMAIN_MAX - DOMAIN_MIN + 1
        start = base + 13 * next(_domain_counter)
        for k in range(n):
            lock = cls.try_lock(DOMAIN_MIN + (start + k) % n)
            if lock is not None:
                return lock
        raise RuntimeError(f"no free ROS domain id in {DOMAIN_MIN}..{DOMAIN_MAX} "
                           f"(all locked in {lock_dir()})")

    @property
    def held(self) -> bool:
        return self._fd is not None

    def release(self) -> None:
        if self._fd is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            finally:
                os.close(self._fd)
                self._fd = None


def unique_domain_id() -> int:
    """A free domain id, reserved until this process exits (prefer `DomainLock.acquire`,
    which can be released)."""
    lock = DomainLock.acquire()
    _held_forever.append(lock)
    return lock.domain_id


_held_forever: list[DomainLock] = []


def reliable(depth: int = 100, transient_local: bool = False) -> QoSProfile:
    """A reliable QoS, optionally latched (transient local) as /scene is."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE,
    )


class ManagedProcess:
    """One child process in its own process group, with its output in a log file."""

    def __init__(self, name: str, argv: Sequence[str], env: dict, log_dir: Path):
        self.name = name
        self.argv = [str(a) for a in argv]
        self.log_path = log_dir / f"{name}.log"
        self._log = open(self.log_path, "wb")
        self.popen = subprocess.Popen(
            self.argv, env=env, stdout=self._log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def signal_group(self, sig: int) -> None:
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            pass

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGINT the group, wait up to `timeout`, then SIGKILL. Returns the exit code."""
        if self.alive():
            self.signal_group(signal.SIGINT)
            try:
                self.popen.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.signal_group(signal.SIGKILL)
                self.popen.wait(timeout=5.0)
        # Children of the group that outlived their parent go too.
        self.signal_group(signal.SIGKILL)
        self._log.close()
        return self.popen.returncode

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")


class Collector:
    """Messages of one topic received by the test node, thread-safe."""

    def __init__(self, graph: "RosGraph", topic: str):
        self.graph = graph
        self.topic = topic
        self._lock = threading.Lock()
        self._messages: list = []
        self.stamps: list[float] = []

    def _callback(self, msg) -> None:
        with self._lock:
            self._messages.append(msg)
            self.stamps.append(time.monotonic())

    @property
    def messages(self) -> list:
        with self._lock:
            return list(self._messages)

    def clear(self) -> None:
        with self._lock:
            self._messages.clear()
            self.stamps.clear()

    def wait_for(self, predicate: Callable[[list], bool] | None = None, timeout: float = 10.0,
                 count: int = 1) -> list:
        """Wait until predicate(messages) holds (default: at least `count` messages)."""
        pred = predicate or (lambda msgs: len(msgs) >= count)
        ok = self.graph.wait_until(lambda: pred(self.messages), timeout)
        msgs = self.messages
        if not ok:
            raise TimeoutError(
                f"{self.topic}: condition not met within {timeout:.1f} s "
                f"({len(msgs)} messages received){self.graph.describe_processes()}")
        return msgs


class RosGraph:
    """A set of processes on one isolated ROS domain, plus an rclpy node in the test process."""

    def __init__(self, log_dir: Path, domain_id: int | None = None):
        # A given id is used as is (locked too when it is free); otherwise a free, locked one.
        self.domain_lock = DomainLock.acquire() if domain_id is None else DomainLock.try_lock(domain_id)
        self.domain_id = self.domain_lock.domain_id if domain_id is None else domain_id
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ)
        self.env.update({
            "ROS_DOMAIN_ID": str(self.domain_id),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "PYTHONUNBUFFERED": "1",
            "RCUTILS_COLORIZED_OUTPUT": "0",
        })
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.processes: list[ManagedProcess] = []
        self.context = rclpy.Context()
        try:
            rclpy.init(context=self.context, domain_id=self.domain_id,
                       signal_handler_options=SignalHandlerOptions.NO)
        except Exception:
            if self.domain_lock is not None:
                self.domain_lock.release()
            raise
        self.node = rclpy.create_node(f"hrc_test_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinning = True
        self._spin_thread = threading.Thread(target=self._spin, daemon=True)
        self._spin_thread.start()

    def _spin(self) -> None:
        while self._spinning and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - shutdown races end the loop
                if not self._spinning:
                    return
                raise

    # -- processes -------------------------------------------------------------------------
    @staticmethod
    def exe(package: str, executable: str) -> str:
        """Path of an installed executable, i.e. what `ros2 run package executable` runs."""
        path = INSTALL / package / "lib" / package / executable
        if not path.exists():
            raise FileNotFoundError(
                f"{path} does not exist: is {package} built (scripts/setup.sh)?")
        return str(path)

    def start(self, name: str, argv: Sequence[str], env: dict | None = None) -> ManagedProcess:
        full_env = dict(self.env)
        full_env.update(env or {})
        proc = ManagedProcess(name, argv, full_env, self.log_dir)
        self.processes.append(proc)
        return proc

    def stop(self, proc: ManagedProcess, timeout: float = 5.0) -> int | None:
        code = proc.stop(timeout)
        return code

    def stop_all(self, timeout: float = 5.0) -> None:
        """Stop processes newest first, one at a time (staggered), then the test node."""
        for proc in reversed(self.processes):
            proc.stop(timeout)
        self._spinning = False
        self._spin_thread.join(timeout=2.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            if self.context.ok():
                rclpy.shutdown(context=self.context)
            if self.domain_lock is not None:   # every process of the graph is gone: free the id
                self.domain_lock.release()

    def describe_processes(self) -> str:
        lines = []
        for p in self.processes:
            state = "running" if p.alive() else f"exited {p.popen.returncode}"
            lines.append(f"\n  {p.name} ({state}), log {p.log_path}")
        return "".join(lines)

    # -- waiting and topics ----------------------------------------------------------------
    @staticmethod
    def wait_until(condition: Callable[[], bool], timeout: float, period: float = 0.02) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            time.sleep(period)
        return bool(condition())

    def wait_for_topic(self, topic: str, timeout: float = 15.0, publishers: int = 1) -> None:
        """Wait until `topic` has at least `publishers` publishers on this domain."""
        ok = self.wait_until(lambda: self.node.count_publishers(topic) >= publishers, timeout)
        if not ok:
            raise TimeoutError(f"no publisher of {topic} within {timeout:.1f} s"
                               f"{self.describe_processes()}")

    def wait_for_subscriber(self, topic: str, timeout: float = 15.0, subscribers: int = 1) -> None:
        ok = self.wait_until(lambda: self.node.count_subscribers(topic) >= subscribers, timeout)
        if not ok:
            raise TimeoutError(f"no subscriber of {topic} within {timeout:.1f} s"
                               f"{self.describe_processes()}")

    def collect(self, topic: str, msg_type, qos: QoSProfile | int | None = None) -> Collector:
        collector = Collector(self, topic)
        self.node.create_subscription(msg_type, topic, collector._callback,
                                      qos if qos is not None else reliable())
        return collector

    def publisher(self, topic: str, msg_type, qos: QoSProfile | int | None = None):
        return self.node.create_publisher(msg_type, topic, qos if qos is not None else reliable())


def print_logs(graph: RosGraph, tail_lines: int = 80, stream=sys.stdout) -> None:
    for p in graph.processes:
        text = p.output().splitlines()
        print(f"----- {p.name}: {' '.join(p.argv)} (last {tail_lines} lines) -----", file=stream)
        for line in text[-tail_lines:]:
            print(line, file=stream)
