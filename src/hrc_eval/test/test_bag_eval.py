"""Bag core and offline evaluation without DDS: a synthetic bag with known answers gives
those answers; a truncated bag is flagged and its readable part evaluated; a bag lacking
topics gets a message naming them; the CLI writes report.md, metrics.json and the plots."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic_bag import ANSWERS, SETTLE, write_synthetic_bag  # noqa: E402


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "synth"
    facts = write_synthetic_bag(path)
    return path, facts


def test_synthetic_bag_gives_the_known_answers(synth):
    from hrc_eval.bag_eval import evaluate_bag

    path, facts = synth
    ev = evaluate_bag(path)
    m = ev.metrics
    assert not ev.truncated and not ev.missing_topics
    for k, v in ANSWERS.items():
        if isinstance(v, float):
            assert m[k] == pytest.approx(v), k
        else:
            assert m[k] == v, k
    assert m["contacts_scene"] == 1
    assert m["decisions"] == 30
    sc, robot = facts["scenario"], facts["robot"]
    expect_sep = float(robot.distance_to_sphere(facts["home"], facts["near"], sc.hand_radius))
    assert m["min_separation_m"] == pytest.approx(expect_sep, abs=1e-9)
    assert expect_sep < sc.distances.d_hum
    assert m["separation_violations_from_joints"] == 1
    settles = [r["settle_time_s"] for r in ev.belief["reaches"]]
    assert settles == pytest.approx(SETTLE, abs=1e-6)
    assert [r["samples"] for r in ev.belief["reaches"]] == [19, 21]
    assert m["algorithm"] == "despot" and m["scenario"] == "default"


def test_min_separation_is_the_worlds_own_at_the_end_of_the_episode(tmp_path):
    """With the world's /diagnostics in the bag, the metric is the world's running minimum at
    the step the table was cleared (not a later one, nor another node's key); the
    recomputation from joints and hands is reported beside it."""
    from hrc_eval.bag_eval import evaluate_bag

    facts = write_synthetic_bag(tmp_path / "diag", world_diagnostics=True)
    m = evaluate_bag(tmp_path / "diag").metrics
    assert m["min_separation_m"] == pytest.approx(0.0987)
    sc, robot = facts["scenario"], facts["robot"]
    expect = float(robot.distance_to_sphere(facts["home"], facts["near"], sc.hand_radius))
    assert m["min_separation_from_joints_m"] == pytest.approx(expect, abs=1e-9)


def test_what_the_robot_cost_the_person_comes_from_the_human_nodes_last_diagnostics(tmp_path):
    from hrc_eval.bag_eval import evaluate_bag

    write_synthetic_bag(tmp_path / "diag", world_diagnostics=True)
    m = evaluate_bag(tmp_path / "diag").metrics
    assert m["human_lost_mean_s"] == pytest.approx(0.42)
    assert m["human_waited_mean_s"] == pytest.approx(0.3)
    assert m["human_rechosen_mean"] == pytest.approx(1.0)
    write_synthetic_bag(tmp_path / "none")          # no human diagnostics: not known
    m = evaluate_bag(tmp_path / "none").metrics
    assert m["human_lost_mean_s"] is None and m["human_rechosen_mean"] is None


def test_metrics_have_the_runner_keys(synth):
    from hrc_eval.bag_eval import evaluate_bag
    from hrc_eval.experiments import aggregate

    ev = evaluate_bag(synth[0])
    runner_keys = set(aggregate([ev.result])["despot"])
    assert runner_keys <= set(ev.metrics)
    assert "belief_accuracy" in ev.metrics


def test_cli_writes_report_metrics_and_plots(synth, tmp_path, capsys):
    from hrc_eval.evaluate import main

    out = tmp_path / "eval"
    assert main([str(synth[0]), "--out", str(out)]) == 0
    for f in ("report.md", "metrics.json", "belief.png", "separation.png", "joints.png", "map.png",
              "planning.png"):
        assert (out / f).is_file(), f
    m = json.loads((out / "metrics.json").read_text())
    assert m["belief_accuracy"] == pytest.approx(0.8)
    text = (out / "report.md").read_text()
    assert "![belief](belief.png)" in text and "belief accuracy" in text
    assert "report:" in capsys.readouterr().out


def test_several_bags_give_a_comparison_table(synth, tmp_path):
    from hrc_eval.evaluate import main

    out = tmp_path / "cmp"
    assert main([str(synth[0]), str(synth[0]), "--out", str(out)]) == 0
    table = (out / "report.md").read_text()
    assert table.count("| synth") == 2
    m = json.loads((out / "metrics.json").read_text())
    assert len(m) == 2 and all(v["belief_accuracy"] == pytest.approx(0.8) for v in m.values())


def test_truncated_bag_is_flagged_and_its_readable_part_evaluated(tmp_path):
    from hrc_bag.bag import BagReader
    from hrc_eval.bag_eval import evaluate_bag

    path = tmp_path / "cut"
    write_synthetic_bag(path, chunk_size=2048)
    f = next(path.glob("*.mcap"))
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * 0.6)])
    r = BagReader(path)
    assert r.truncated and 0 < len(r.messages)
    ev = evaluate_bag(path)
    assert ev.truncated and any("truncated" in n for n in ev.messages)
    assert ev.metrics["truncated"] is True
    assert ev.metrics["decisions"] > 0 and ev.metrics["min_separation_m"] is not None


def test_bag_lacking_topics_names_them(tmp_path, capsys):
    from hrc_eval.evaluate import main

    path = tmp_path / "thin"
    write_synthetic_bag(path, topics={"/human/hand"})
    assert main([str(path), "--out", str(tmp_path / "e")]) == 1
    err = capsys.readouterr().err
    for t in ("/task_status", "/joint_states", "/planner/status", "/safety/events",
              "/human/goal_belief", "/human/true_goal"):
        assert t in err, t
    assert "/human/hand" not in err.split("lacks", 1)[1].split(":")[0]


def test_missing_bag_path_is_a_usage_error(tmp_path, capsys):
    from hrc_eval.evaluate import main

    assert main([str(tmp_path / "nope")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_gap_tracker_counts_lost_messages():
    from hrc_bag.bag import GapTracker

    g = GapTracker()
    for s in (1, 2, 3, 6, 7, 10):
        g.add(s)
    assert g.gaps == 4 and g.gap_events == 2
    g2 = GapTracker()        # two publishers interleaved, the second loses its 12th message
    for s in (1, 10, 2, 11, 3, 13, 4, 14):
        g2.add(s, publishers=2)
    assert g2.gaps == 1 and not g2.exact
    # a second publisher that joined after the last count is not taken for losses
    g3, known = GapTracker(), {"n": 1}
    seqs = [(1, 5), (2, 30), (1, 6), (2, 31), (2, 32), (1, 7), (2, 33)]
    for k, (pub, seq) in enumerate(seqs):
        if k == 1:
            known["n"] = 2            # the graph now shows both publishers
        g3.add(seq, lambda: known["n"])
    assert g3.gaps == 0


def test_qos_yaml_round_trip_and_subscription_choice():
    from hrc_bag.bag import QosInfo, parse_qos_yaml, qos_yaml, subscription_qos

    offered = [QosInfo(reliability=2, durability=2), QosInfo(reliability=1, durability=1, depth=1)]
    assert parse_qos_yaml(qos_yaml(offered)) == offered
    assert "best_effort" in qos_yaml(offered)
    sub = subscription_qos(offered)
    assert (sub.reliability, sub.durability) == (2, 2)        # best effort, volatile
    sub = subscription_qos([QosInfo(reliability=1, durability=1, depth=1)])
    assert (sub.reliability, sub.durability) == (1, 1)        # reliable, transient local
    assert np.isfinite(sub.depth)
