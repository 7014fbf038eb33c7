"""`evaluate_belief`: how well the tracker names the can a simulated hand reaches for.

Headless and seeded. Episodes come from hrc_sim's human core on hrc_prm's scenario when both
are importable (else from hrc_belief.reach_model, the same motion model; the output says
which). The tracker runs with its shipped defaults (beta was fitted on other seeds by
calibrate_belief). The two baselines get their sharpness fitted by maximum likelihood on the
evaluation data itself, the most favourable setting for them:
  nearest   - P proportional to exp(-k |g - p_t|)
  direction - P proportional to exp(k cos(v, g - p_t)), v the hand's velocity over 0.3 s.
Prints a table and, as its last line, one JSON object.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import fields

import numpy as np

from .goal_inference import GoalInference, InferenceParams
from .scoring import fit_scale, metrics, probabilities, replay
from .sources import load_layout, make_episodes


def time_updates(n_goals: int = 24, n_points: int = 20000, seed: int = 0) -> dict:
    """Wall time of GoalInference.update with n_goals goals on a reaching hand (microseconds)."""
    rng = np.random.default_rng(seed)
    goals = np.column_stack([rng.uniform(0.3, 0.8, n_goals), rng.uniform(-0.5, 0.5, n_goals),
                             np.full(n_goals, 0.85)])
    est = GoalInference(InferenceParams(), [f"g{i}" for i in range(n_goals)], goals)
    # a hand going back and forth between two points at 0.5 m/s, 10 Hz, with noise
    a, b = np.array([1.2, 0.0, 0.9]), goals[0]
    pts, p, target = [], a.copy(), b
    for _ in range(n_points):
        d = target - p
        if np.linalg.norm(d) < 0.06:
            target = a if target is b else b
            d = target - p
        p = p + d / np.linalg.norm(d) * 0.05 + rng.normal(0, 0.003, 3)
        pts.append((float(p[0]), float(p[1]), float(p[2])))
    per = np.empty(n_points)
    clock = time.perf_counter_ns
    for i, q in enumerate(pts):
        t0 = clock()
        est.update(0.1 * (i + 1), q)
        per[i] = clock() - t0
    # The mean is the conservative figure: on a shared machine preempted calls inflate it;
    # the median is the cost of an uninterrupted call.
    return {"goals": n_goals, "updates": n_points, "mean_us": float(per.mean() / 1e3),
            "p50_us": float(np.percentile(per, 50) / 1e3),
            "p99_us": float(np.percentile(per, 99) / 1e3)}


def evaluate(scenario: str, reaches: int, seed: int, source: str = "auto", dt: float = 0.1,
             noise: float = 0.01, params: InferenceParams | None = None,
             robot_period_s: float = 0.0) -> dict:
    params = params or InferenceParams()
    episodes, used = make_episodes(scenario, reaches, seed, source, dt, noise, robot_period_s)
    sc = replay(episodes, params)
    F, mask, true, reach, t_in, progress = sc.arrays()
    out = {"scenario": scenario, "source": used, "seed": seed, "dt": dt, "noise": noise,
           "robot_period_s": robot_period_s,
           "goals": len(load_layout(scenario).goal_ids) if used == "model"
           else len(episodes[0].goal_ids), "episodes": len(episodes),
           "params": {f.name: getattr(params, f.name) for f in fields(params)}, "methods": {}}
    for name, k in (("ioc", params.beta), ("nearest", None), ("direction", None)):
        fitted = k is None
        k = fit_scale(F[name], mask, true, upper=1000.0) if fitted else k
        m = metrics(probabilities(F[name], mask, k), true, reach, t_in, progress, sc.n_reaches)
        m["scale"] = k
        m["scale_fitted_on_eval_data"] = fitted
        out["methods"][name] = m
    return out


def _evaluate_and_print(a, scenario: str, params: InferenceParams) -> dict:
    """One scenario's evaluation: printed as a table and a JSON summary line, and returned."""
    t0 = time.perf_counter()
    res = evaluate(scenario, a.reaches, a.seed, a.source, a.dt, a.noise, params,
                   a.robot_period)
    res["timing"] = time_updates(24)
    res["seconds"] = time.perf_counter() - t0
    ms = res["methods"]
    robot = f", a can taken every {a.robot_period:g} s" if a.robot_period > 0 else ""
    print(f"scenario {res['scenario']} ({res['goals']} cans), source {res['source']}, "
          f"{ms['ioc']['reaches']} reaches, {ms['ioc']['steps']} scored steps, seed {a.seed}"
          f"{robot}")
    print(f"{'method':10} {'scale':>9} {'half_path':>9} {'time_acc':>8} {'settle_s':>8} "
          f"{'log_loss':>8}")
    for name, m in ms.items():
        print(f"{name:10} {m['scale']:9.2f} {m['half_path_accuracy']:9.3f} "
              f"{m['time_accuracy']:8.3f} {m['settle_time_s']:8.3f} {m['log_loss']:8.4f}")
    tm = res["timing"]
    print(f"update with {tm['goals']} goals: mean {tm['mean_us']:.1f} us, p50 {tm['p50_us']:.1f} "
          f"us, p99 {tm['p99_us']:.1f} us ({tm['updates']} updates)")
    ioc = ms["ioc"]
    summary = {
        "scenario": res["scenario"], "source": res["source"], "reaches": ioc["reaches"],
        "seed": a.seed, "half_path_accuracy": ioc["half_path_accuracy"],
        "time_accuracy": ioc["time_accuracy"], "settle_time_s": ioc["settle_time_s"],
        "settled_fraction": ioc["settled_fraction"], "log_loss": ioc["log_loss"],
        "log_loss_nearest": ms["nearest"]["log_loss"],
        "log_loss_direction": ms["direction"]["log_loss"],
        "half_path_accuracy_nearest": ms["nearest"]["half_path_accuracy"],
        "half_path_accuracy_direction": ms["direction"]["half_path_accuracy"],
        "update_us": tm["mean_us"], "update_us_p50": tm["p50_us"], "update_us_p99": tm["p99_us"],
        "update_goals": tm["goals"],
        "beta": params.beta, "adapt_to_noise": params.adapt_to_noise,
    }
    print(json.dumps(summary))
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="evaluate_belief", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="default",
                    help="scenario name, or several comma-separated (default: default)")
    ap.add_argument("--reaches", type=int, default=600, help="number of reaches (default 600)")
    ap.add_argument("--seed", type=int, default=0, help="first episode seed (default 0)")
    ap.add_argument("--source", default="auto", choices=("auto", "hrc_sim", "model"),
                    help="episode source: hrc_sim's human core, reach_model, or auto")
    ap.add_argument("--dt", type=float, default=0.1, help="hand point period, s (default 0.1)")
    ap.add_argument("--noise", type=float, default=0.01,
                    help="hand noise, m/sqrt(s) (default 0.01, hrc_sim's default)")
    ap.add_argument("--beta", type=float, default=None, help="override the shipped beta")
    ap.add_argument("--fixed-beta", action="store_true",
                    help="do not adapt beta to the estimated hand noise")
    ap.add_argument("--robot-period", type=float, default=0.0,
                    help="stand-in robot: a random remaining can leaves every this many s "
                         "(hrc_sim source; the hand retargets when it loses its can)")
    ap.add_argument("--json", help="also write the full results to this file: "
                                   "{evaluations: [one per scenario], provenance}")
    a = ap.parse_args(argv)
    params = InferenceParams()
    if a.beta is not None:
        params = params.with_(beta=a.beta)
    if a.fixed_beta:
        params = params.with_(adapt_to_noise=False)
    evaluations = []
    for scenario in [x.strip() for x in a.scenario.split(",") if x.strip()]:
        res = _evaluate_and_print(a, scenario, params)
        evaluations.append(res)
    if a.json:
        from hrc_common.provenance import provenance
        with open(a.json, "w") as f:
            json.dump({"evaluations": evaluations,
                       "provenance": provenance(["evaluate_belief", *(sys.argv[1:] if argv is None
                                                                      else argv)])}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
