"""run_stack.sh records the run (recorder first, stopped last) and evaluates the bag: the
bag is complete and its evaluation agrees with the world's own summary."""
from __future__ import annotations

import json
import os
import subprocess

from harness import REPO_ROOT


def test_run_stack_records_and_evaluates_the_run(tmp_path):
    from hrc_bag.bag import BagReader

    out = tmp_path / "run"
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)
    # The default table: with three cans the arm cleared it in 2.4 s, before the recorder had
    # found every topic (it polls the graph, and the planner does not wait for it).
    proc = subprocess.run([str(REPO_ROOT / "scripts" / "run_stack.sh"), "--skip-setup", "--seed", "1",
                           "--scenario", "default", "--timeout", "60", "--out", str(out)],
                          capture_output=True, text=True, timeout=180, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert f"bag:    {out}/bag" in proc.stdout and f"report: {out}/eval/report.md" in proc.stdout
    assert "belief accuracy" in proc.stdout
    bag = BagReader(out / "bag")
    assert not bag.truncated                     # the recorder was stopped cleanly, last
    for t in ("/joint_states", "/human/hand", "/scene", "/task_status", "/planner/status",
              "/human/goal_belief", "/human/true_goal", "/safety/events", "/markers"):
        assert t in bag.topics, t
    stats = json.loads((out / "bag" / "record_stats.json").read_text())
    # exact for one publisher per topic; several (/markers, /diagnostics) are an estimate
    assert sum(t["lost"] for t in stats["topics"].values() if t["lost_exact"]) == 0, stats
    assert sum(t["lost"] for t in stats["topics"].values()) <= 5, stats
    assert sum(json.loads((out / "summary.json").read_text())["cans_by_agent"].values()) == 6
    world = json.loads((out / "world_summary.json").read_text())
    m = json.loads((out / "eval" / "metrics.json").read_text())
    assert m["done"] == 1 and world["done"] is True
    assert abs(m["completion_time_mean_s"] - world["completion_time_s"]) <= 0.06
    assert m["cans_by_agent_mean"] == {k: float(v) for k, v in world["cans_by_agent"].items()}
    assert m["separation_violations"] == world["safety_events"]["separation_violations"]
    assert m["contacts"] + m["contacts_scene"] == world["safety_events"]["contacts"]
    assert abs(m["min_separation_m"] - world["min_separation_m"]) < 1e-3   # its /diagnostics
    # the recomputation pairs joint states and hands by stamp: it matched the world's to 1e-9
    # m in the runs tried, but a topic the recorder discovers late can miss the closest
    # moment; it cannot find one closer than the world (beyond the pairing's centimetre)
    assert m["min_separation_from_joints_m"] >= world["min_separation_m"] - 0.01
    assert m["decision_time_p50_s"] > 0
    # The ground truth was recorded from the human's first reach on (the recorder found the
    # topic in time). Belief accuracy needs a reach the human finished: the arm may take all
    # cans first, while the human reaches for its first (its can is then gone).
    assert stats["topics"]["/human/true_goal"]["messages"] >= 1
    if world["cans_by_agent"].get("human", 0) > 0:
        assert m["belief_accuracy"] is not None
    assert (out / "eval" / "map.png").exists()


def test_run_stack_no_record(tmp_path):
    script = str(REPO_ROOT / "scripts" / "run_stack.sh")
    ok = subprocess.run([script, "--help"], capture_output=True, text=True, timeout=10)
    assert "--no-record" in ok.stdout
