"""Hostile humans and the world's safety layer in the headless runner."""
import json

from hrc_eval.episode import EpisodeConfig, run_episode
from hrc_eval.experiments import HUMANS, build_parser, main
from hrc_sim.config import node_defaults

FAST = EpisodeConfig(planner={"trials_per_step": 4, "num_scenarios": 16, "search_depth": 20},
                     max_time_s=60.0)


def test_presets_name_human_node_parameters():
    assert set(HUMANS) == {"nominal", "erratic", "fast", "curved"}
    for preset in HUMANS.values():
        assert set(preset) <= set(node_defaults("human"))
    assert HUMANS["fast"]["speed"] == 2.0
    args = build_parser().parse_args(["--human", "fast", "--no-safety", "--hand-speed", "1.5"])
    assert args.human == "fast" and args.no_safety and args.human_speed == 1.5


def test_the_safety_layer_changes_the_episode_and_is_counted():
    # an oblivious hand: the layer's effect alone (a reacting one changes its course too)
    fast_hand = FAST.changed(algorithm="greedy", seed=4, human={"speed": 2.0, "reaction": "oblivious"},
                             planner={"model_human_speed": 0.5})
    on = run_episode(fast_hand)
    off = run_episode(fast_hand.changed(world={"safety_enabled": False}))
    assert on.done and off.done
    assert on.speed_reductions > 0 and off.speed_reductions == 0 and off.protective_stops == 0
    assert on.completion_time_s != off.completion_time_s
    assert on.contacts_arm_standing <= on.contacts


def test_run_experiments_hostile_options_reach_the_results(tmp_path):
    out = tmp_path / "exp"
    assert main(["--algorithms", "greedy", "--episodes", "1", "--human", "curved",
                 "--no-safety", "--out", str(out), "--no-progress"]) == 0
    res = json.loads((out / "results.json").read_text())
    cfg = res["episodes"][0]["config"]
    assert res["human"] == "curved" and res["safety"] is False
    assert cfg["human"]["motion"] == "minjerk" and cfg["human"]["hesitate_prob"] == 0.3
    assert cfg["world"]["safety_enabled"] is False
    for key in ("contacts_arm_standing", "protective_stops_mean", "watchdog"):
        assert key in res["greedy"]
