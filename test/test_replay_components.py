"""hrc_eval's `replay_components`: a recorded run's hand and scene replayed into a fresh belief
tracker (real processes over DDS, on the bag's /clock); its outputs are recorded under
/replay/ and compared with the recorded beliefs by stamp."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from harness import INSTALL, unique_domain_id

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src" / "hrc_eval" / "test"))
from synthetic_bag import T0, write_synthetic_bag  # noqa: E402

EXE = INSTALL / "hrc_eval" / "lib" / "hrc_eval" / "replay_components"


def test_replayed_belief_tracker_outputs_are_recorded_and_compared(tmp_path):
    from hrc_bag.bag import BagReader

    bag = tmp_path / "run"
    write_synthetic_bag(bag)
    out = tmp_path / "cmp"
    proc = subprocess.run([str(EXE), str(bag), "--out", str(out), "--no-planner", "--rate", "2",
                           "--domain", str(unique_domain_id())],
                          capture_output=True, text=True, timeout=120)
    logs = "".join(p.read_text(errors="replace") for p in (out / "logs").glob("*.log")) \
        if (out / "logs").exists() else ""
    assert proc.returncode == 0, proc.stdout + proc.stderr + logs
    r = BagReader(out / "replay_bag")
    assert not r.truncated
    beliefs = r.decoded(["/replay/human/goal_belief"])["/replay/human/goal_belief"]
    fresh = [m for _, m in beliefs if not m.stale]
    assert len(fresh) >= 100                      # 150 hand points at 50 Hz in 3 s
    hand_stamps = {T0 + ms * 1_000_000 for ms in range(0, 3000, 20)}
    assert all(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec in hand_stamps for m in fresh)
    assert all(sorted(m.goal_ids) == ["can_1", "can_2", "can_3"] for m in fresh)
    comp = json.loads((out / "comparison.json").read_text())
    b = comp["belief"]["human"]
    assert b["matched"] >= 20 and b["replayed"] == len(fresh)
    assert b["replayed_accuracy"] is not None and b["recorded_accuracy"] == 0.8
    assert (out / "comparison.md").read_text().startswith("# Component replay")


def test_replay_components_usage_errors(tmp_path):
    proc = subprocess.run([str(EXE), str(tmp_path / "nope"), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "does not exist" in proc.stderr
    thin = tmp_path / "thin"
    write_synthetic_bag(thin, topics={"/joint_states"})
    proc = subprocess.run([str(EXE), str(thin), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1 and "/scene" in proc.stderr
