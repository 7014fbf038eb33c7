"""`evaluate_belief`: how well the tracker names the can a simulated hand reaches for, and how
well calibrated it is, over the ways people move.

Headless and seeded. Episodes come from hrc_sim's human core on hrc_prm's scenario with one of
its presets (nominal, curved, erratic, fast) when both packages are importable (else from
hrc_belief.reach_model, the nominal model only; the output says which); every episode starts
a fresh tracker. Methods: the tracker with its shipped defaults (its hypotheses' prior was
fitted on other seeds by calibrate_belief), its fixed-beta variant, and two baselines whose
sharpness is fitted by maximum likelihood on the evaluation data itself, the most favourable
setting for them:
  nearest   - P proportional to exp(-k |g - p_t|)
  direction - P proportional to exp(k cos(v, g - p_t)), v the hand's velocity over 0.3 s.
Prints a table per evaluation and, after each, one JSON line; --json writes everything and a
reliability plot.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import fields

import numpy as np

from .goal_inference import DEFAULT_BETA, GoalInference, InferenceParams, fixed_beta_params
from .scoring import fit_scale, metrics, probabilities, replay
from .sources import load_layout, make_episodes


def time_updates(n_goals: int = 24, n_points: int = 20000, seed: int = 0,
                 params: InferenceParams | None = None) -> dict:
    """Wall time of GoalInference.update with n_goals goals on a reaching hand (microseconds)."""
    rng = np.random.default_rng(seed)
    goals = np.column_stack([rng.uniform(0.3, 0.8, n_goals), rng.uniform(-0.5, 0.5, n_goals),
                             np.full(n_goals, 0.85)])
    est = GoalInference(params or InferenceParams(), [f"g{i}" for i in range(n_goals)], goals)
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
             robot_period_s: float = 0.0, human: str = "nominal") -> dict:
    params = params or InferenceParams()
    episodes, used = make_episodes(scenario, reaches, seed, source, dt, noise, robot_period_s,
                                   human)
    sc = replay(episodes, params, variants={"fixed_beta": fixed_beta_params(params)})
    F, mask, true, reach, t_in, progress = sc.arrays()
    out = {"scenario": scenario, "source": used, "seed": seed, "dt": dt, "noise": noise,
           "human": human, "robot_period_s": robot_period_s,
           "goals": len(load_layout(scenario).goal_ids) if used == "model"
           else len(episodes[0].goal_ids), "episodes": len(episodes),
           "params": {f.name: getattr(params, f.name) for f in fields(params)}, "methods": {}}
    for name in ("tracker", "fixed_beta"):
        m = metrics(F[f"probs:{name}"], true, reach, t_in, progress, sc.n_reaches)
        m["scale"], m["scale_fitted_on_eval_data"] = math.nan, False
        out["methods"][name] = m
    for name, k in (("nearest", None), ("direction", None)):
        fitted = k is None
        k = fit_scale(F[name], mask, true, upper=1000.0) if fitted else k
        m = metrics(probabilities(F[name], mask, k), true, reach, t_in, progress, sc.n_reaches)
        m["scale"] = k
        m["scale_fitted_on_eval_data"] = fitted
        out["methods"][name] = m
    return out


def _evaluate_and_print(a, scenario: str, human: str, noise: float,
                        params: InferenceParams) -> dict:
    """One evaluation: printed as a table and a JSON summary line, and returned."""
    t0 = time.perf_counter()
    res = evaluate(scenario, a.reaches, a.seed, a.source, a.dt, noise, params,
                   a.robot_period, human)
    res["timing"] = time_updates(24, params=params)
    res["seconds"] = time.perf_counter() - t0
    ms = res["methods"]
    robot = f", a can taken every {a.robot_period:g} s" if a.robot_period > 0 else ""
    tr = ms["tracker"]
    print(f"scenario {res['scenario']} ({res['goals']} cans), human {human}, noise {noise:g}, "
          f"source {res['source']}, {tr['reaches']} reaches, {tr['steps']} scored steps, "
          f"seed {a.seed}{robot}")
    print(f"{'method':10} {'scale':>8} {'half_path':>9} {'time_acc':>8} {'settle_s':>8} "
          f"{'log_loss':>8} {'ECE':>6}   accuracy per tenth of the reach")
    for name, m in ms.items():
        scale = "" if math.isnan(m["scale"]) else f"{m['scale']:.2f}"
        tenths = " ".join("  - " if math.isnan(x) else f"{x:.2f}" for x in m["decile_accuracy"])
        print(f"{name:10} {scale:>8} {m['half_path_accuracy']:9.3f} {m['time_accuracy']:8.3f} "
              f"{m['settle_time_s']:8.3f} {m['log_loss']:8.4f} {m['ece']:6.3f}   {tenths}")
    tm = res["timing"]
    print(f"update with {tm['goals']} goals: mean {tm['mean_us']:.1f} us, p50 {tm['p50_us']:.1f} "
          f"us, p99 {tm['p99_us']:.1f} us ({tm['updates']} updates)")
    summary = {
        "scenario": res["scenario"], "human": human, "noise": noise, "source": res["source"],
        "reaches": tr["reaches"], "seed": a.seed,
        "half_path_accuracy": tr["half_path_accuracy"], "time_accuracy": tr["time_accuracy"],
        "settle_time_s": tr["settle_time_s"], "settled_fraction": tr["settled_fraction"],
        "log_loss": tr["log_loss"], "ece": tr["ece"],
        **{f"{key}_{name}": ms[name][key] for name in ("fixed_beta", "nearest", "direction")
           for key in ("log_loss", "ece", "half_path_accuracy")},
        "update_us": tm["mean_us"], "update_us_p50": tm["p50_us"], "update_us_p99": tm["p99_us"],
        "update_goals": tm["goals"], "hypotheses": len(params.hypotheses),
    }
    print(json.dumps(summary))
    return res


def reliability_plot(evaluations: list, path: str) -> str:
    """Reliability diagram of every evaluation (accuracy of the most likely goal against its
    probability), tracker, fixed-beta variant and baselines; written to path (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(evaluations)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False)
    for ax, ev in zip(axes.flat, evaluations):
        ax.plot([0, 1], [0, 1], color="0.7", lw=1)
        for name, m in ev["methods"].items():
            rel = m["reliability"]
            ax.plot([r["confidence"] for r in rel], [r["accuracy"] for r in rel], marker="o",
                    ms=3, label=f"{name} (ECE {m['ece']:.3f})")
        ax.set_title(f"{ev['scenario']}, {ev['human']}, noise {ev['noise']:g}", fontsize=9)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_xlabel("probability of the most likely goal")
        ax.set_ylabel("how often it is the goal")
        ax.legend(fontsize=7, loc="upper left")
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="evaluate_belief", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="default",
                    help="scenario name, or several comma-separated (default: default)")
    ap.add_argument("--human", default="nominal",
                    help="hrc_sim's human preset, or several comma-separated: nominal, curved, "
                         "erratic, fast (default: nominal)")
    ap.add_argument("--reaches", type=int, default=600, help="number of reaches (default 600)")
    ap.add_argument("--seed", type=int, default=0, help="first episode seed (default 0)")
    ap.add_argument("--source", default="auto", choices=("auto", "hrc_sim", "model"),
                    help="episode source: hrc_sim's human core, reach_model, or auto")
    ap.add_argument("--dt", type=float, default=0.1, help="hand point period, s (default 0.1)")
    ap.add_argument("--noise", default="0.01",
                    help="hand noise, m/sqrt(s), or several comma-separated (default 0.01, "
                         "hrc_sim's default)")
    ap.add_argument("--beta", type=float, default=None,
                    help="evaluate the fixed-beta tracker with this beta as the tracker")
    ap.add_argument("--fixed-beta", action="store_true",
                    help="evaluate the fixed-beta variant as the tracker (no beta belief)")
    ap.add_argument("--robot-period", type=float, default=0.0,
                    help="stand-in robot: a random remaining can leaves every this many s "
                         "(hrc_sim source; the hand retargets when it loses its can)")
    ap.add_argument("--json", help="also write the full results to this file: {evaluations: "
                                   "[one per scenario and human], provenance}, and a "
                                   "reliability plot next to it (same name, .png)")
    a = ap.parse_args(argv)
    from hrc_sim.human import HUMAN_PRESETS
    humans = [x.strip() for x in a.human.split(",") if x.strip()]
    unknown = [h for h in humans if h not in HUMAN_PRESETS]
    if unknown or not humans:
        ap.error(f"--human: unknown preset {', '.join(unknown) or '(none)'}; "
                 f"choose from {', '.join(HUMAN_PRESETS)}")
    params = InferenceParams()
    if a.fixed_beta or a.beta is not None:
        params = fixed_beta_params(params, a.beta if a.beta is not None else DEFAULT_BETA)
    evaluations = []
    try:
        noises = [float(x) for x in a.noise.split(",") if x.strip()]
    except ValueError:
        ap.error(f"--noise: expected numbers, got {a.noise!r}")
    if not noises or not all(math.isfinite(x) and x >= 0 for x in noises):
        ap.error(f"--noise: expected finite numbers >= 0, got {a.noise!r}")
    for scenario in [x.strip() for x in a.scenario.split(",") if x.strip()]:
        for human in humans:
            for noise in noises:
                evaluations.append(_evaluate_and_print(a, scenario, human, noise, params))
    if a.json:
        from hrc_common.provenance import provenance
        with open(a.json, "w") as f:
            json.dump({"evaluations": evaluations,
                       "provenance": provenance(["evaluate_belief", *(sys.argv[1:] if argv is None
                                                                      else argv)])}, f, indent=1)
        plot = reliability_plot(evaluations, a.json.rsplit(".", 1)[0] + ".png")
        print(f"wrote {a.json} and {plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
