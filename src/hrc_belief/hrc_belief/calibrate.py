"""`calibrate_belief`: fit beta, and the reset rule's thresholds, by maximum likelihood.

For every combination of the reset parameters on a small grid the tracker is replayed over
seeded simulated episodes (training seeds, disjoint from evaluate_belief's default seeds), and
beta is fitted by maximising the likelihood of the true goal at every REACH step (a convex 1-D
problem, see scoring.fit_scale). The combination with the lowest mean log-loss wins. The result
is printed as a table and, on the last line, as one JSON object; the shipped defaults
(goal_inference.DEFAULT_BETA and config/belief_tracker.yaml) are set from it by hand.
"""
from __future__ import annotations

import argparse
import itertools
import json
import sys
import time

from .goal_inference import InferenceParams
from .scoring import fit_scale, mean_log_loss, replay
from .sources import make_episodes

GRID = {
    "rest_speed": (0.1, 0.15, 0.25),
    "rest_time_s": (0.1, 0.3),
    "turn_cos": (0.0, 0.5),
}
UPPER = 50000.0      # search bound for beta, 1/m


def calibrate(scenarios, reaches: int, seed: int, source: str = "auto", dt: float = 0.1,
              noise: float = 0.01, grid: dict = GRID) -> dict:
    data, used, per = [], None, {}
    for name in scenarios:
        eps, used = make_episodes(name, reaches, seed, source, dt, noise)
        per[name] = eps
        data.extend(eps)
    rows = []
    keys = list(grid)
    for values in itertools.product(*(grid[k] for k in keys)):
        params = InferenceParams(**dict(zip(keys, values)))
        F, mask, true, *_ = replay(data, params).arrays()
        beta = fit_scale(F["ioc"], mask, true, upper=UPPER)
        rows.append({**dict(zip(keys, values)), "beta": beta,
                     "log_loss": mean_log_loss(F["ioc"], mask, true, beta), "steps": len(true)})
    best = min(rows, key=lambda r: r["log_loss"])
    params = InferenceParams(**{k: best[k] for k in keys})
    per_scenario = {}
    for name, eps in per.items():
        F, mask, true, *_ = replay(eps, params).arrays()
        b = fit_scale(F["ioc"], mask, true, upper=UPPER)
        per_scenario[name] = {"beta": b, "log_loss": mean_log_loss(F["ioc"], mask, true, b),
                              "log_loss_at_best": mean_log_loss(F["ioc"], mask, true,
                                                                best["beta"])}
    F, mask, true, *_ = replay(data, params).arrays()
    curve = {b: mean_log_loss(F["ioc"], mask, true, b)
             for b in (10.0, 100.0, 300.0, 1000.0, 2000.0, 5000.0, 10000.0, 30000.0)}
    return {"source": used, "scenarios": list(scenarios), "reaches_per_scenario": reaches,
            "seed": seed, "dt": dt, "noise": noise, "grid": rows, "best": best,
            "per_scenario": per_scenario, "log_loss_vs_beta": curve}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="calibrate_belief", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", action="append",
                    help="scenario name (repeatable; default: default, cans12, cans24)")
    ap.add_argument("--reaches", type=int, default=300, help="reaches per scenario")
    ap.add_argument("--seed", type=int, default=1000, help="first training seed")
    ap.add_argument("--source", default="auto", choices=("auto", "hrc_sim", "model"))
    ap.add_argument("--dt", type=float, default=0.1, help="hand point period, s")
    ap.add_argument("--noise", type=float, default=0.01, help="hand noise, m/sqrt(s)")
    ap.add_argument("--json", help="also write the result to this file")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    res = calibrate(a.scenario or ["default", "cans12", "cans24"], a.reaches, a.seed, a.source,
                    a.dt, a.noise)
    res["seconds"] = time.perf_counter() - t0
    print(f"source: {res['source']}, scenarios: {', '.join(res['scenarios'])}, "
          f"{a.reaches} reaches each, seeds from {a.seed}")
    print(f"{'rest_speed':>10} {'rest_time_s':>11} {'turn_cos':>8} {'beta':>9} {'log_loss':>9}")
    for r in sorted(res["grid"], key=lambda r: r["log_loss"]):
        print(f"{r['rest_speed']:10.2f} {r['rest_time_s']:11.2f} {r['turn_cos']:8.2f} "
              f"{r['beta']:9.1f} {r['log_loss']:9.4f}")
    print("best thresholds, beta fitted per scenario:")
    for name, r in res["per_scenario"].items():
        print(f"  {name:12s} beta {r['beta']:9.1f}  log_loss {r['log_loss']:.4f} "
              f"(at the pooled beta {r['log_loss_at_best']:.4f})")
    print("pooled log-loss vs beta: " + ", ".join(
        f"{b:g}: {v:.4f}" for b, v in res["log_loss_vs_beta"].items()))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)
    print(json.dumps({"best": res["best"], "source": res["source"],
                      "seconds": round(res["seconds"], 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
