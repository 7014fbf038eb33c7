"""scripts/run_stack.sh end to end: the whole stack (world, human, belief tracker, DESPOT planner)
clears the default table, writes summary.json, renders, and leaves no process behind."""
from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

from harness import REPO_ROOT


def test_run_stack_clears_the_table_writes_the_summary_and_leaves_no_process(tmp_path):
    out = tmp_path / "run"
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)
    proc = subprocess.run(
        [str(REPO_ROOT / "scripts" / "run_stack.sh"), "--skip-setup", "--scenario", "default",
         "--seed", "2", "--timeout", "90", "--out", str(out), "--render"],
        capture_output=True, text=True, timeout=180, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    for key in ("done", "completion_time_s", "cans_by_agent", "min_separation_m",
                "safety_events"):
        assert key in summary
    assert summary["done"] is True
    agents = summary["cans_by_agent"]
    assert sum(agents.values()) == 6 and agents["robot"] >= 1, agents
    assert 1.0 < summary["completion_time_s"] < 90.0
    assert summary["algorithm"] == "despot"
    assert set(summary["nodes"]) == {"world", "human", "belief_tracker", "planner"}
    assert "table cleared     : yes" in proc.stdout
    assert (out / "episode.gif").stat().st_size > 10_000 and (out / "frame.png").exists()
    # every node stopped: nothing still runs with this run's folder on its command line
    left = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True)
    assert left.stdout.strip() == "", f"orphans: {left.stdout}"


def test_run_stack_help_and_bad_option():
    script = str(REPO_ROOT / "scripts" / "run_stack.sh")
    ok = subprocess.run([script, "--help"], capture_output=True, text=True, timeout=10)
    assert ok.returncode == 0 and "--scenario" in ok.stdout and "--timeout" in ok.stdout
    bad = subprocess.run([script, "--no-such-option"], capture_output=True, text=True, timeout=10)
    assert bad.returncode == 2 and "unknown option" in bad.stderr
    assert not Path("runs").joinpath("--no-such-option").exists()
    bad_alg = subprocess.run([script, "--algorithm", "magic"], capture_output=True, text=True, timeout=10)
    assert bad_alg.returncode == 2 and "magic" in bad_alg.stderr
