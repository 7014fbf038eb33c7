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


# -- DDS security (SROS2 enclaves): see docs/SROS2.md --------------------------------------------
TALK = r"""
import sys, time, rclpy
from std_msgs.msg import String
rclpy.init()
n = rclpy.create_node(sys.argv[1])
got = []
if sys.argv[2] == "pub":
    p = n.create_publisher(String, "/hrc_sros2_check", 10)
else:
    n.create_subscription(String, "/hrc_sros2_check", lambda m: got.append(m.data), 10)
print("started", flush=True)
t0 = time.time()
while time.time() - t0 < float(sys.argv[3]) and not got:
    if sys.argv[2] == "pub":
        p.publish(String(data="secret"))
    rclpy.spin_once(n, timeout_sec=0.05)
print("received", len(got), flush=True)
n.destroy_node()
rclpy.try_shutdown()
"""


def test_make_keystore_and_security_enforce(tmp_path):
    """The keystore script makes valid, CA-signed identities and documents; with
    ROS_SECURITY_STRATEGY=Enforce a node either talks only to authenticated peers (a Fast DDS
    with security) or refuses to start (the PyPI wheels: built without -DSECURITY=ON)."""
    ks = tmp_path / "keystore"
    script = harness.REPO_ROOT / "scripts" / "make_keystore.sh"
    out = subprocess.run([str(script), str(ks), "/hrc/talker", "/hrc/listener"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    ca = ks / "public" / "ca.cert.pem"
    for enclave in ("talker", "listener"):
        d = ks / "enclaves" / "hrc" / enclave
        for f in ("cert.pem", "key.pem", "identity_ca.cert.pem", "permissions_ca.cert.pem",
                  "governance.p7s", "permissions.p7s"):
            assert (d / f).is_file(), f
        assert subprocess.run(["openssl", "verify", "-CAfile", str(ca), str(d / "cert.pem")],
                              capture_output=True, timeout=30).returncode == 0
        for doc in ("governance.p7s", "permissions.p7s"):
            v = subprocess.run(["openssl", "smime", "-verify", "-in", str(d / doc), "-CAfile",
                                str(ca), "-out", os.devnull], capture_output=True, timeout=30)
            assert v.returncode == 0, v.stderr
        subject = subprocess.run(["openssl", "x509", "-in", str(d / "cert.pem"), "-noout",
                                  "-subject"], capture_output=True, text=True, timeout=30).stdout
        assert f"/hrc/{enclave}" in subject

    lock = DomainLock.acquire()
    try:
        base = dict(os.environ, ROS_DOMAIN_ID=str(lock.domain_id),
                    ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
        secure = dict(base, ROS_SECURITY_KEYSTORE=str(ks), ROS_SECURITY_ENABLE="true",
                      ROS_SECURITY_STRATEGY="Enforce")

        def run(name, role, env, enclave=None, seconds="8"):
            e = dict(env)
            if enclave:
                e["ROS_SECURITY_ENCLAVE_OVERRIDE"] = enclave
            return subprocess.Popen([sys.executable, "-c", TALK, name, role, seconds], env=e,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

        probe = run("talker", "pub", secure, "/hrc/talker", seconds="0.1")
        text = probe.communicate(timeout=60)[0]
        if "doesn't have the security libraries" in text:
            # Fail closed: Enforce with a Fast DDS lacking security starts no node at all.
            assert probe.returncode != 0 and "started" not in text
            assert "-DSECURITY=ON" in text
            missing = run("talker", "pub", dict(secure, ROS_SECURITY_ENCLAVE_OVERRIDE="/hrc/nobody"),
                          seconds="0.1").communicate(timeout=60)[0]
            assert "does not exist" in missing and "started" not in missing
            return
        assert probe.returncode == 0, text
        # A Fast DDS with security: the two enclaves talk, an unsecured listener hears nothing.
        talker = run("talker", "pub", secure, "/hrc/talker", seconds="15")
        listener = run("listener", "sub", secure, "/hrc/listener", seconds="12")
        outsider = run("outsider", "sub", base, seconds="12")
        try:
            assert "received 1" in listener.communicate(timeout=60)[0]
            assert "received 0" in outsider.communicate(timeout=60)[0]
        finally:
            talker.kill()
            talker.wait(timeout=10)
    finally:
        lock.release()
