"""The headless experiment runner: deterministic for a seed, every algorithm clears the table."""
import json

import numpy as np
import pytest

from hrc_eval.episode import EpisodeConfig, run_episode
from hrc_eval.experiments import aggregate, episode_seeds, main
from hrc_eval.paired import paired_differences

FAST = dict(planner={"trials_per_step": 4, "num_scenarios": 16, "search_depth": 20}, max_time_s=60.0)


def strip(result):
    d = result.as_dict()
    d.pop("wall_time_s")
    d.pop("decision_times_s")
    return d


def test_same_seed_same_episode():
    a = run_episode(EpisodeConfig(algorithm="despot", seed=7, **FAST))
    b = run_episode(EpisodeConfig(algorithm="despot", seed=7, **FAST))
    assert strip(a) == strip(b)
    c = run_episode(EpisodeConfig(algorithm="greedy", seed=8, **FAST))
    d = run_episode(EpisodeConfig(algorithm="greedy", seed=9, **FAST))
    assert c.completion_time_s != d.completion_time_s or c.cans_by_agent != d.cans_by_agent


@pytest.mark.parametrize("algorithm", ["despot", "predict_then_act", "greedy", "oracle",
                                       "clairvoyant"])
def test_each_algorithm_clears_the_default_table(algorithm):
    r = run_episode(EpisodeConfig(algorithm=algorithm, seed=3, **FAST))
    assert r.done, r.as_dict()
    assert sum(r.cans_by_agent.values()) == 6
    assert r.cans_by_agent["robot"] >= 1
    assert r.decisions == len(r.decision_times_s) > 0


def test_episode_seeds_are_shared_across_algorithms_and_distinct():
    s = episode_seeds(0, 5)
    assert s == episode_seeds(0, 5) and len(set(s)) == 5


def test_run_experiments_writes_results_with_the_documented_keys(tmp_path, capsys):
    out = tmp_path / "exp"
    code = main(["--algorithms", "greedy,despot", "--episodes", "2", "--trials-per-step", "4",
                 "--scenarios-k", "16", "--depth", "20", "--out", str(out), "--no-progress"])
    assert code == 0
    res = json.loads((out / "results.json").read_text())
    for alg in ("greedy", "despot"):
        for key in ("episodes", "completion_time_mean_s", "completion_time_stderr_s", "contacts",
                    "separation_violations", "min_separation_m", "brakes_mean",
                    "decision_time_p99_s"):
            assert key in res[alg], key
        assert res[alg]["episodes"] == 2
    assert (out / "experiments.png").stat().st_size > 1000
    assert "| greedy |" in capsys.readouterr().out
    assert res["paired"]["despot"]["reference"] == "greedy"
    assert res["paired"]["despot"]["episodes"] == 2


def test_unknown_algorithm_is_a_usage_error(tmp_path):
    assert main(["--algorithms", "magic", "--out", str(tmp_path)]) == 2


def test_aggregate_counts_only_finished_episodes_in_completion_time():
    base = {"cans_by_agent": {"robot": 1, "human": 1}, "contacts": 0, "contacts_scene": 0,
            "separation_violations": 1, "min_separation_m": 0.3, "brakes": 2, "conflicts": 0,
            "decisions": 3, "decision_times_s": [0.01, 0.02, 0.03], "wall_time_s": 1.0}
    rs = [dict(base, config={"algorithm": "x"}, done=True, completion_time_s=4.0),
          dict(base, config={"algorithm": "x"}, done=True, completion_time_s=6.0),
          dict(base, config={"algorithm": "x"}, done=False, completion_time_s=None)]
    a = aggregate(rs)["x"]
    assert a["episodes"] == 3 and a["done"] == 2
    assert a["completion_time_mean_s"] == pytest.approx(5.0)
    assert a["completion_time_stderr_s"] == pytest.approx(1.0)
    assert a["separation_violations"] == 3


def test_paired_differences_are_taken_per_seed_and_count_wins():
    def ep(alg, seed, t, done=True):
        return {"config": {"algorithm": alg, "seed": seed, "max_time_s": 30.0}, "done": done,
                "completion_time_s": t if done else None}
    rs = [ep("greedy", 1, 4.0), ep("greedy", 2, 6.0), ep("greedy", 3, 5.0),
          ep("despot", 3, 4.0), ep("despot", 1, 3.0), ep("despot", 2, 7.0, done=False)]
    p = paired_differences(rs, "greedy")["despot"]
    # seed 1: -1, seed 2: 30 - 6 = +24 (unfinished: the time limit), seed 3: -1
    assert p["episodes"] == 3 and p["faster"] == 2 and p["slower"] == 1
    assert p["mean_s"] == pytest.approx(22.0 / 3) and p["median_s"] == pytest.approx(-1.0)
    assert paired_differences(rs, "oracle") == {}


def test_explicit_seeds_are_the_episodes_run(tmp_path):
    from hrc_eval.experiments import parse_seeds
    assert parse_seeds("0-3,7") == [0, 1, 2, 3, 7] and parse_seeds("5") == [5]
    with pytest.raises(ValueError):
        parse_seeds("a-b")
    out = tmp_path / "exp"
    assert main(["--algorithms", "greedy", "--seeds", "3,5", "--out", str(out), "--no-progress"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["seeds"] == [3, 5]
    assert [e["config"]["seed"] for e in res["episodes"]] == [3, 5]
    assert main(["--algorithms", "greedy", "--seeds", "x", "--out", str(out)]) == 2
    assert main(["--algorithms", "greedy", "-P", "nonsense=1", "--out", str(out)]) == 2


def test_the_runner_plans_with_the_shipped_configuration_but_the_wall_time_cap():
    """What run_experiments measures is config/planner.yaml: one file for node and runner;
    only the load-dependent 70 ms cap is off (documented in hrc_eval.episode)."""
    from hrc_planner.config import PlannerConfig
    assert EpisodeConfig().planner_config() == PlannerConfig.shipped(time_budget_s=0.0)
    assert EpisodeConfig(planner={"trials_per_step": 7}).planner_config().trials_per_step == 7
    assert EpisodeConfig(planner={"time_budget_s": 0.07}).planner_config().time_budget_s == 0.07


def test_a_search_command_takes_effect_after_the_decision_delay():
    """The runner's DESPOT commands arrive 40 ms after their control step, as live; with no
    delay the episode is another one."""
    slow = run_episode(EpisodeConfig(algorithm="despot", seed=2, **FAST))
    instant = run_episode(EpisodeConfig(algorithm="despot", seed=2, decision_delay_s=0.0, **FAST))
    assert EpisodeConfig(algorithm="despot").delay_s() == pytest.approx(0.04)
    assert EpisodeConfig(algorithm="greedy").delay_s() == 0.0
    assert slow.done and instant.done
    assert (slow.completion_time_s, slow.min_separation_m, slow.brakes) != \
        (instant.completion_time_s, instant.min_separation_m, instant.brakes)


def test_no_planner_leaves_the_table_to_the_human():
    r = run_episode(EpisodeConfig(algorithm="none", seed=1, max_time_s=60.0))
    assert r.done and r.cans_by_agent["robot"] == 0 and r.decisions == 0
    assert [t["by"] for t in r.taken] == ["human"] * 6
    assert all(a["t"] < b["t"] for a, b in zip(r.taken, r.taken[1:]))


def test_node_parameter_changes_are_checked_against_the_nodes_specs():
    """An episode changes parameters by the nodes' names: a misspelt name or a wrong type is
    refused with the node named, not ignored."""
    from hrc_common.node_runner import UsageError
    assert EpisodeConfig(human={"speed": 2}).human_values()["speed"] == 2.0
    assert EpisodeConfig(world={"safety_enabled": False}).world_values()["safety_enabled"] is False
    with pytest.raises(UsageError, match="human node: unknown parameters \\['sped'\\]"):
        EpisodeConfig(human={"sped": 2.0}).human_values()
    with pytest.raises(UsageError, match="world node: parameter dt: expected float"):
        EpisodeConfig(world={"dt": "fast"}).world_values()
    with pytest.raises(UsageError, match="unknown parameters \\['trials'\\]"):
        EpisodeConfig(planner={"trials": 3}).planner_config()


def test_the_arm_speed_while_moving_is_reported_as_a_fraction_of_the_limit():
    """The robot alone (the person's first reach an hour away) clears the table; the
    fastest joint's speed while moving is a fraction of its limit, p90 above the median."""
    r = run_episode(EpisodeConfig(algorithm="greedy", seed=0, human={"start_delay": 3600.0}))
    assert r.done and r.cans_by_agent["robot"] == 6
    assert 0.0 < r.arm_speed_fraction_p50 <= r.arm_speed_fraction_p90 <= 1.0 + 1e-9


def test_the_oracle_is_told_each_persons_true_goal(monkeypatch):
    """As the human node's /<h>/true_goal tells the oracle node: every decision the oracle
    makes while the person reaches knows the can they reach for."""
    from hrc_planner.pomdp import planners

    seen = []
    decide = planners.DespotPlanner.decide

    def spy(self, inp):
        seen.append(list(inp.true_goals))
        return decide(self, inp)

    monkeypatch.setattr(planners.DespotPlanner, "decide", spy)
    r = run_episode(EpisodeConfig(algorithm="oracle", seed=3, **FAST))
    assert r.done and seen
    known = [g for goals in seen for g in goals if g >= 0]
    assert len(known) > len(seen) // 2, seen


def test_the_clairvoyant_is_told_the_people_s_future_as_they_then_move(monkeypatch):
    """Each decision's future (people_future) starts where the person is and, for an
    oblivious person, its next step is where the person is one control step later unless the
    arm took a can in between (a reacting person's future assumes the arm keeps away)."""
    from hrc_planner.pomdp import planners

    futures, hands = [], []
    decide = planners.ClairvoyantPlanner.decide

    def spy(self, inp):
        futures.append(inp.future.copy())
        hands.append(np.asarray(inp.hands[0], float))
        return decide(self, inp)

    monkeypatch.setattr(planners.ClairvoyantPlanner, "decide", spy)
    r = run_episode(EpisodeConfig(algorithm="clairvoyant", seed=3, **FAST).changed(
        human={"reaction": "oblivious"}))
    assert r.done and len(futures) > 10
    assert all(f.shape == (1, 21, 7) for f in futures)      # search_depth 20 + now
    assert all(np.allclose(f[0, 0, :3], h) for f, h in zip(futures, hands))
    # one control step on, the person is where the previous future said (decisions are one
    # control step apart while the loop plans every step)
    agree = [np.allclose(a[0, 1, :3], b[0, 0, :3], atol=1e-9)
             for a, b in zip(futures, futures[1:])]
    assert sum(agree) > 0.8 * len(agree)
