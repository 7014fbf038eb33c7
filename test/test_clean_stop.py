"""Every node stops cleanly: SIGINT or SIGTERM ends it with exit code 0, no error line in its
output, and nothing it started left running."""
from __future__ import annotations

import os
import re
import signal
import time

import pytest

ERROR_LINE = re.compile(r"\[ERROR\]|Traceback|Failed to publish|context is not valid|\] error")


def node_argv(g, name, tmp_path):
    if name == "world":
        return [g.exe("hrc_sim", "world"), "--ros-args", "-p", "scenario:=default",
                "-p", f"summary_path:={tmp_path / 'world.json'}"]
    if name == "human":
        return [g.exe("hrc_sim", "human"), "--ros-args", "-p", "scenario:=default"]
    if name == "belief_tracker":
        return [g.exe("hrc_belief", "belief_tracker"), "--ros-args", "-p", "human_ids:=['*']"]
    if name == "planner":
        return [g.exe("hrc_planner", "planner"), "--ros-args", "-p", "scenario:=default",
                "-p", f"summary_path:={tmp_path / 'planner.json'}"]
    if name == "record":
        return [g.exe("hrc_bag", "record"), "--ros-args", "-p", f"output:={tmp_path / 'bag'}"]
    raise ValueError(name)


def children(pid: int) -> list[int]:
    out = []
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                stat = open(f"/proc/{p}/stat").read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(stat[1]) == pid:
                out.append(int(p))
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_every_node_of_the_stack_stops_cleanly(ros_graph, tmp_path, sig):
    """The whole graph runs an episode, then each node gets the signal (the planner first,
    as run_stack.sh stops them) while the others still publish."""
    g = ros_graph
    procs = {}
    procs["record"] = g.start("record", node_argv(g, "record", tmp_path))
    procs["world"] = g.start("world", node_argv(g, "world", tmp_path))
    procs["belief_tracker"] = g.start("belief_tracker", node_argv(g, "belief_tracker", tmp_path))
    procs["planner"] = g.start("planner", node_argv(g, "planner", tmp_path))
    procs["human"] = g.start("human", node_argv(g, "human", tmp_path))
    assert g.wait_until(lambda: "ready: model warm" in procs["planner"].output(), 90), \
        procs["planner"].output()[-2000:]
    worker = children(procs["planner"].pid)
    assert worker, "the planner runs its search in a worker process"
    time.sleep(1.0)       # a second of the episode: every node publishing and receiving
    for name in ("planner", "belief_tracker", "human", "world", "record"):
        p = procs[name]
        p.signal_group(sig)
        assert g.wait_until(lambda: not p.alive(), 15), f"{name} did not stop on {sig.name}"
        out = p.output()
        assert p.popen.returncode == 0, f"{name} exited {p.popen.returncode}:\n{out[-2000:]}"
        bad = [line for line in out.splitlines() if ERROR_LINE.search(line)]
        assert not bad, f"{name} logged errors on {sig.name}: {bad}"
    def alive(pid):
        try:
            return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return False
    assert g.wait_until(lambda: not any(alive(w) for w in worker), 5), \
        "the planner's worker processes outlived it"
    assert (tmp_path / "planner.json").stat().st_size > 0     # what was to be written, was
    assert (tmp_path / "world.json").stat().st_size > 0
    assert (tmp_path / "bag" / "metadata.yaml").exists()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_the_player_stops_cleanly_mid_replay(ros_graph, tmp_path, sig):
    """`play` looping a bag (here a short recording of the world alone) stops on the signal."""
    g = ros_graph
    rec = g.start("record", node_argv(g, "record", tmp_path))
    world = g.start("world", node_argv(g, "world", tmp_path))
    assert g.wait_until(lambda: "recording /joint_states" in rec.output(), 60), rec.output()[-2000:]
    time.sleep(1.0)
    for p in (world, rec):
        p.signal_group(signal.SIGINT)
        assert g.wait_until(lambda: not p.alive(), 15)
    play = g.start("play", [g.exe("hrc_bag", "play"), str(tmp_path / "bag"), "--ros-args",
                            "-p", "loop:=true"])
    assert g.wait_until(lambda: g.node.count_publishers("/joint_states") >= 1, 30)
    time.sleep(1.0)
    play.signal_group(sig)
    assert g.wait_until(lambda: not play.alive(), 15), "play did not stop"
    out = play.output()
    assert play.popen.returncode == 0, out[-2000:]
    assert not [line for line in out.splitlines() if ERROR_LINE.search(line)], out[-2000:]
