"""Isolation: test graphs reserve their ROS domain id with the same flock lock files as
scripts/run_stack.sh, hold them for the graph's life, and use localhost-only discovery."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import harness
from harness import DomainLock, RosGraph, lock_dir


def _locked_elsewhere(domain_id: int) -> bool:
    """Whether another process (the `flock` CLI, as run_stack.sh uses) finds the id taken."""
    path = lock_dir() / f"{domain_id}.lock"
    return subprocess.run(["flock", "-n", str(path), "true"], timeout=10).returncode != 0


def test_run_stack_and_the_harness_lock_the_same_files():
    text = (harness.REPO_ROOT / "scripts" / "run_stack.sh").read_text()
    assert 'LOCK_DIR="${TMPDIR:-/tmp}/hrc-domains"' in text
    assert re.search(r'exec \{LOCK_FD\}>"\$LOCK_DIR/\$cand\.lock"', text)
    assert 'flock -n "$LOCK_FD"' in text
    assert lock_dir() == __import__("pathlib").Path(os.environ.get("TMPDIR") or "/tmp") / "hrc-domains"


def test_locks_are_exclusive_and_released(monkeypatch):
    a = DomainLock.acquire()
    b = DomainLock.acquire()
    try:
        assert a.domain_id != b.domain_id
        assert 1 <= a.domain_id <= 100 and 1 <= b.domain_id <= 100
        assert DomainLock.try_lock(a.domain_id) is None        # even within one process
        assert _locked_elsewhere(a.domain_id)
    finally:
        a.release()
        b.release()
    assert not _locked_elsewhere(a.domain_id)
    again = DomainLock.try_lock(a.domain_id)
    assert again is not None
    again.release()


def test_an_id_held_by_a_run_stack_style_flock_is_skipped(monkeypatch):
    # Find the id the harness would pick next, let another process hold it the way
    # run_stack.sh does (flock on an open fd), and check the harness takes another one.
    probe = DomainLock.acquire()
    wanted = probe.domain_id
    probe.release()
    holder = subprocess.Popen(
        ["bash", "-c", f'exec {{fd}}>"{lock_dir()}/{wanted}.lock"; flock -n "$fd" && '
                       f'echo locked && exec sleep 30'], stdout=subprocess.PIPE, text=True,
        start_new_session=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        # the same start offset as the probe: reset the per-process counter's effect
        monkeypatch.setenv("HRC_TEST_DOMAIN_BASE", str((wanted - 1) % 100))
        monkeypatch.setattr(harness, "_domain_counter", iter([0, 0, 0]))
        got = DomainLock.acquire()
        try:
            assert got.domain_id != wanted
        finally:
            got.release()
    finally:
        os.killpg(holder.pid, signal.SIGKILL)
        holder.wait(timeout=10)
    assert not _locked_elsewhere(wanted)     # the lock went with the process


def test_a_graph_holds_its_lock_for_its_life_and_is_localhost_only(tmp_path):
    g = RosGraph(tmp_path / "logs")
    try:
        assert g.domain_lock.held and _locked_elsewhere(g.domain_id)
        assert g.env["ROS_DOMAIN_ID"] == str(g.domain_id)
        assert g.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
        p = g.start("child", [sys.executable, "-c",
                              "import os; print(os.environ['ROS_DOMAIN_ID'], "
                              "os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])"])
        assert g.wait_until(lambda: not p.alive(), 30)
        assert p.output().split() == [str(g.domain_id), "LOCALHOST"]
    finally:
        g.stop_all()
    assert not g.domain_lock.held
    deadline = time.monotonic() + 5
    while _locked_elsewhere(g.domain_id) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _locked_elsewhere(g.domain_id)
