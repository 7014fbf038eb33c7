"""The same seed gives the same person live and headless: with the arm standing still, the
human of `run_stack.sh --seed N --algorithm none` takes the cans of the runner's episode with
seed N, in the same order, at the same times."""
from __future__ import annotations

import json

import pytest

from harness import reliable
from hrc_msgs.msg import TaskStatus

from hrc_eval.episode import EpisodeConfig, run_episode

SEED = 11


@pytest.mark.realtime
def test_the_live_human_repeats_the_runner_episode_of_its_seed(ros_graph, tmp_path):
    g = ros_graph
    summary = tmp_path / "world.json"
    status = g.collect("/task_status", TaskStatus, qos=reliable(50, transient_local=True))
    g.start("world", [g.exe("hrc_sim", "world"), "--ros-args", "-p", "scenario:=default",
                      "-p", "wait_for_ready:=human", "-p", f"summary_path:={summary}"])
    g.start("human", [g.exe("hrc_sim", "human"), "--ros-args", "-p", "scenario:=default",
                      "-p", f"seed:={SEED}", "-p", "wait_for_start:=true"])
    status.wait_for(lambda ms: any(m.done for m in ms), timeout=90)
    assert g.wait_until(lambda: summary.exists() and json.loads(summary.read_text())["done"], 10)
    live = json.loads(summary.read_text())
    headless = run_episode(EpisodeConfig(algorithm="none", seed=SEED))
    assert headless.done and headless.cans_by_agent == {"robot": 0, "human": 6}
    assert [t["id"] for t in live["taken"]] == [e["id"] for e in headless.taken]
    # Each can within a few world steps of its headless time (DDS and timer jitter).
    for a, b in zip(live["taken"], headless.taken):
        assert abs(a["t"] - b["t"]) < 0.1, (live["taken"], headless.taken)
    assert abs(live["completion_time_s"] - headless.completion_time_s) < 0.1
