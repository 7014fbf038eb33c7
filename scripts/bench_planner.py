#!/usr/bin/env python3
"""Decision time of the HRC planners, and the DESPOT trial budget that fits the control step.

For each scenario, draws belief states along a real episode (the headless runner with the
greedy planner), then times each planner's `decide` on those states: DESPOT at several trial
budgets (deterministic, what the experiment runner uses) and at the node's wall-time budget.
Prints a table and writes JSON. The trial budget whose p99 stays under the control step is the
one to use in batch experiments; quote it with the machine's load.

    .venv/bin/python scripts/bench_planner.py --scenarios default,cans12 --out bench/results/planner.json
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("hrc_prm", "hrc_sim", "hrc_belief", "hrc_planner", "hrc_eval"):
    sys.path.insert(0, str(ROOT / "src" / pkg))


def sample_inputs(scenario: str, n: int, seed: int):
    """PlannerInputs seen along a greedy episode (arm, hand, cans, belief as they occur)."""
    from hrc_eval.episode import EpisodeConfig, run_episode
    import hrc_planner.pomdp.planners as planners

    seen = []
    orig = planners.GreedyPlanner.decide

    def spy(self, inp):
        seen.append(inp)
        return orig(self, inp)

    planners.GreedyPlanner.decide = spy
    try:
        s = seed
        while len(seen) < n:
            run_episode(EpisodeConfig(scenario=scenario, algorithm="greedy", seed=s))
            s += 1
    finally:
        planners.GreedyPlanner.decide = orig
    idx = np.linspace(0, len(seen) - 1, n).astype(int)
    return [seen[i] for i in idx]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default="default")
    ap.add_argument("--trials", default="10,20,40", help="comma-separated DESPOT trial budgets")
    ap.add_argument("--time-budget", type=float, default=0.07, help="the node's wall budget, s")
    ap.add_argument("--states", type=int, default=60, help="belief states per scenario")
    ap.add_argument("--scenarios-k", type=int, default=None, help="default: config/planner.yaml's")
    ap.add_argument("--depth", type=int, default=None, help="default: config/planner.yaml's")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "planner.json"))
    args = ap.parse_args(argv)

    from hrc_eval.episode import EpisodeConfig, build_episode_stack

    rows = []
    for scenario in args.scenarios.split(","):
        inputs = sample_inputs(scenario, args.states, args.seed)
        # the planner node's configuration (config/planner.yaml), built by the one factory
        base = EpisodeConfig(scenario=scenario, seed=args.seed,
                             planner={k: v for k, v in (("num_scenarios", args.scenarios_k),
                                                        ("search_depth", args.depth)) if v})
        variants = [("greedy", base.changed(algorithm="greedy")),
                    ("predict_then_act", base.changed(algorithm="predict_then_act"))]
        variants += [(f"despot trials={t}", base.changed(planner={"trials_per_step": int(t)}))
                     for t in args.trials.split(",")]
        variants.append((f"despot time={args.time_budget}s",
                         base.changed(planner={"trials_per_step": 0,
                                               "time_budget_s": args.time_budget})))
        for name, cfg in variants:
            planner = build_episode_stack(cfg).planner
            times, trials = [], []
            for inp in inputs:
                planner.locator.last = None
                t0 = time.perf_counter()
                d = planner.decide(inp)
                times.append(time.perf_counter() - t0)
                trials.append(d.stats.get("trials", 0))
            t = np.array(times) * 1e3
            rows.append({"scenario": scenario, "planner": name, "states": len(t),
                         "p50_ms": float(np.percentile(t, 50)), "p90_ms": float(np.percentile(t, 90)),
                         "p99_ms": float(np.percentile(t, 99)), "max_ms": float(t.max()),
                         "trials_mean": float(np.mean(trials))})
            r = rows[-1]
            print(f"{scenario:10s} {name:24s} p50 {r['p50_ms']:7.1f}  p90 {r['p90_ms']:7.1f}  "
                  f"p99 {r['p99_ms']:7.1f}  max {r['max_ms']:7.1f} ms  trials {r['trials_mean']:.1f}",
                  flush=True)
    load = os.getloadavg()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    pc = EpisodeConfig().planner_config()
    out.write_text(json.dumps({"rows": rows, "loadavg": load,
                               "K": args.scenarios_k or pc.num_scenarios,
                               "depth": args.depth or pc.search_depth}, indent=1))
    print(f"load average {load[0]:.2f}; wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
