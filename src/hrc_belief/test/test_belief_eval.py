"""Input filter, motion model, calibration and evaluation (no DDS)."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_belief.goal_inference import DEFAULT_BETA, InferenceParams
from hrc_belief.hand_filter import HandFilter, workspace_box
from hrc_belief.reach_model import CARRY, GRASP, REACH, HandModel, builtin_layout, \
    simulate_episode
from hrc_belief.scoring import fit_scale, mean_log_loss, replay
from hrc_belief.sources import make_episodes

# Use the real human core (hrc_sim) and scenarios (hrc_prm) from the source tree when present.
SRC = Path(__file__).resolve().parents[2]
for pkg in ("hrc_prm", "hrc_sim"):
    if (SRC / pkg / pkg).is_dir() and str(SRC / pkg) not in sys.path:
        sys.path.append(str(SRC / pkg))


def test_hand_filter_counts_each_reason():
    lo, hi = workspace_box((0.55, 0.0, 0.36), (0.8, 1.2, 0.72), 1.0, 1.5)
    f = HandFilter("world", max_age_s=1.0, max_future_s=0.5, box_lo=lo, box_hi=hi)
    now = 100.0
    assert f.check(99.9, (1.2, 0.0, 0.9), "world", now) is None
    cases = [((99.95, (math.nan, 0, 0.9), "world"), "non_finite"),
             ((99.95, (1.2, math.inf, 0.9), "world"), "non_finite"),
             ((99.95, (1.2, 0.0, 0.9), "map"), "wrong_frame"),
             ((98.0, (1.2, 0.0, 0.9), "world"), "stale_stamp"),
             ((101.0, (1.2, 0.0, 0.9), "world"), "future_stamp"),
             ((99.8, (1.2, 0.0, 0.9), "world"), "out_of_order"),
             ((99.9, (1.2, 0.0, 0.9), "world"), "out_of_order"),      # duplicate stamp
             ((99.95, (50.0, 0.0, 0.9), "world"), "outside_workspace"),
             ((99.95, (1.0, 0.0, 3.0), "world"), "outside_workspace")]
    for (stamp, p, frame), reason in cases:
        assert f.check(stamp, p, frame, now) == reason
    assert f.check(99.95, (1.1, 0.0, 0.9), "", now) is None           # empty frame: world
    nobox = HandFilter("world")
    assert nobox.check(99.96, (1e308, 0.0, 0.9), "world", now) == "outside_workspace"
    assert nobox.check(99.96, (50.0, 0.0, 0.9), "world", now) is None  # no table box yet
    assert f.accepted == 2 and f.dropped_total == len(cases)
    assert f.dropped["out_of_order"] == 2 and f.dropped["non_finite"] == 2


def test_reach_model_is_seeded_and_clears_the_table():
    lay = builtin_layout("default")
    a = simulate_episode(lay.goal_ids, lay.goals, lay.starts[0], lay.dropoffs[0], rng=5)
    b = simulate_episode(lay.goal_ids, lay.goals, lay.starts[0], lay.dropoffs[0], rng=5)
    assert np.array_equal(a.hand, b.hand) and a.goal == b.goal
    assert a.remaining[-1] == ()
    starts = np.sum((a.phase[1:] == REACH) & (a.phase[:-1] != REACH))
    assert starts == len(lay.goal_ids)
    assert GRASP in a.phase and CARRY in a.phase
    steps = np.linalg.norm(np.diff(a.hand[a.phase == REACH], axis=0), axis=1)
    assert np.median(steps) == pytest.approx(0.05, abs=0.005)      # 0.5 m/s at 10 Hz


def test_noise_is_configurable():
    lay = builtin_layout("default")
    kw = dict(goal_ids=lay.goal_ids, goals=lay.goals, start=lay.starts[0],
              dropoff=lay.dropoffs[0], rng=1, max_cans=1)
    quiet = simulate_episode(model=HandModel(noise=0.0), **kw)
    loud = simulate_episode(model=HandModel(noise=0.2), **kw)
    dev = lambda ep: np.linalg.norm(np.diff(ep.hand[ep.phase == REACH], 2, axis=0), axis=1).mean()  # noqa: E731
    assert dev(quiet) < 1e-9 < dev(loud)


def test_shipped_beta_is_near_the_maximum_likelihood_optimum():
    eps, source = make_episodes("default", 150, 1000, "auto")
    F, mask, true, *_ = replay(eps, InferenceParams()).arrays()
    fitted = fit_scale(F["ioc"], mask, true, upper=50000.0)
    at = mean_log_loss(F["ioc"], mask, true, DEFAULT_BETA)
    assert at <= mean_log_loss(F["ioc"], mask, true, DEFAULT_BETA / 4)
    assert at <= mean_log_loss(F["ioc"], mask, true, DEFAULT_BETA * 4)
    assert DEFAULT_BETA / 2 < fitted < DEFAULT_BETA * 2, (source, fitted)


def test_evaluate_meets_the_targets_and_prints_json(capsys):
    from hrc_belief.evaluate_belief import main
    assert main(["--scenario", "default", "--reaches", "150", "--seed", "0"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    res = json.loads(out[-1])
    for key in ("half_path_accuracy", "time_accuracy", "settle_time_s", "log_loss",
                "log_loss_nearest", "log_loss_direction", "update_us"):
        assert key in res and math.isfinite(res[key])
    assert res["half_path_accuracy"] >= 0.9
    assert res["log_loss"] < res["log_loss_direction"] < res["log_loss_nearest"]
    assert "ioc" in out[1] or "method" in out[1]


def test_evaluation_is_deterministic_for_a_seed():
    from hrc_belief.evaluate_belief import evaluate
    a = evaluate("default", 30, 7)
    b = evaluate("default", 30, 7)
    assert a["methods"] == b["methods"]


def test_a_robot_taking_cans_makes_the_hand_retarget_and_the_tracker_follows():
    from hrc_belief.evaluate_belief import evaluate
    from hrc_belief.sources import real_core_available
    if not real_core_available():
        pytest.skip("needs hrc_sim's human core (it retargets; reach_model does not)")
    eps, _ = make_episodes("default", 60, 5, "hrc_sim", robot_period_s=1.5)
    retargets = sum(1 for ep in eps for k in range(1, len(ep.t))
                    if ep.phase[k] == REACH == ep.phase[k - 1] and ep.goal[k] != ep.goal[k - 1])
    assert retargets > 0
    res = evaluate("default", 150, 5, "hrc_sim", robot_period_s=1.5)["methods"]
    assert res["tracker"]["log_loss"] < res["direction"]["log_loss"] < res["nearest"]["log_loss"]
    with pytest.raises(ValueError):
        make_episodes("default", 10, 0, "model", robot_period_s=1.5)


def test_evaluation_over_presets_gives_calibration_deciles_and_a_reliability_plot(tmp_path, capsys):
    from hrc_belief.evaluate_belief import main
    from hrc_belief.sources import real_core_available
    if not real_core_available():
        pytest.skip("the human presets are hrc_sim's")
    out = tmp_path / "belief.json"
    assert main(["--scenario", "default", "--human", "nominal,curved", "--noise", "0.05",
                 "--reaches", "40", "--seed", "3", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert [e["human"] for e in data["evaluations"]] == ["nominal", "curved"]
    for ev in data["evaluations"]:
        assert set(ev["methods"]) == {"tracker", "fixed_beta", "nearest", "direction"}
        for m in ev["methods"].values():
            assert 0.0 <= m["ece"] <= 1.0 and len(m["decile_accuracy"]) == 10
            assert sum(r["steps"] for r in m["reliability"]) == m["steps"]
        # a hand 5x noisier than the calibrated one: one beta is overconfident, the
        # tracker is not
        tr, fixed = ev["methods"]["tracker"], ev["methods"]["fixed_beta"]
        assert tr["log_loss"] < fixed["log_loss"] and tr["ece"] < fixed["ece"]
    assert (tmp_path / "belief.png").stat().st_size > 1000
    with pytest.raises(SystemExit):
        main(["--human", "sideways", "--reaches", "5"])


def test_calibration_fits_a_population_prior_over_hypotheses(capsys):
    from hrc_belief.calibrate import calibrate, fit_mixture
    P = np.array([[0.9, 0.1], [0.8, 0.3], [0.2, 0.6]])
    w, loss = fit_mixture([P])
    grid = [(-np.log(P @ np.array([a, 1 - a]))).mean() for a in np.linspace(0, 1, 101)]
    assert loss == pytest.approx(min(grid), abs=1e-3) and w.sum() == pytest.approx(1.0)
    res = calibrate(["default"], ["nominal", "curved"], [0.05], reaches=15, seed=1000)
    assert 1 <= len(res["hypotheses"]) <= res["candidates"]
    assert sum(h[-1] for h in res["hypotheses"]) == pytest.approx(1.0, abs=0.01)
    assert InferenceParams(hypotheses=tuple(res["hypotheses"])).hypotheses
