"""scripts/paired_runs.py pairs two runs by seed (only seeds both finished) and
scripts/results_table.py renders the pairs."""
from __future__ import annotations

import json
import math
import subprocess
import sys

from harness import REPO_ROOT


def write_run(folder, episodes):
    folder.mkdir()
    eps = [{"config": {"seed": s, "algorithm": alg}, "done": done, "completion_time_s": t,
            "contacts": c} for s, alg, done, t, c in episodes]
    (folder / "results.json").write_text(json.dumps({"episodes": eps}))


def test_two_runs_are_paired_on_the_seeds_both_finished(tmp_path):
    write_run(tmp_path / "on", [(1, "despot", True, 6.0, 0), (2, "despot", True, 7.0, 1),
                                (3, "despot", False, None, 0), (4, "despot", True, 9.0, 0),
                                (1, "greedy", True, 1.0, 5)])
    write_run(tmp_path / "off", [(1, "despot", True, 5.0, 2), (2, "despot", True, 5.5, 0),
                                 (3, "despot", True, 4.0, 3)])
    out = tmp_path / "pairs.json"
    run = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "paired_runs.py"),
                          "--case", "fast", str(tmp_path / "on"), str(tmp_path / "off"),
                          "--out", str(out)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    c = json.loads(out.read_text())["paired_runs"]["fast"]
    assert c["pairs"] == 2 and sorted(c["seeds"]) == [1, 2] and c["not_done"] == 1
    assert math.isclose(c["difference_mean_s"], 1.25)            # (1.0 + 1.5) / 2
    assert math.isclose(c["difference_stderr_s"], 0.25)          # sd 0.354 / sqrt(2)
    assert (c["first_contacts"], c["second_contacts"]) == (1, 2)
    table = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "results_table.py"),
                            "--print", str(out)], capture_output=True, text=True, timeout=60)
    assert "| fast | 2 | 6.50 | 5.25 | +1.25 +- 0.25 | 1 | 2 |" in table.stdout


def test_runs_without_a_common_seed_are_an_error(tmp_path):
    write_run(tmp_path / "a", [(1, "despot", True, 6.0, 0)])
    write_run(tmp_path / "b", [(2, "despot", True, 6.0, 0)])
    run = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "paired_runs.py"),
                          "--case", "x", str(tmp_path / "a"), str(tmp_path / "b"),
                          "--out", str(tmp_path / "o.json")], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "share no finished seed" in run.stderr
