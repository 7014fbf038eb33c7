#!/usr/bin/env python3
"""scripts/bench_belief.py: the goal tracker's update time by number of goals (table + JSON).

Times `GoalInference.update` on a hand going back and forth at 0.5 m/s, 10 Hz, with noise
(`evaluate_belief.time_updates`), for the shipped tracker (its hypotheses) and its fixed-beta
variant, interleaved over several rounds so that both see the same machine load; quotes
medians. A benchmark script, not a timed test: the figures depend on the machine.
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _pkg in ("hrc_common", "hrc_belief"):   # the pure-Python cores, from the source tree
    sys.path.insert(0, str(ROOT / "src" / _pkg))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/bench_belief.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--goals", default="6,12,24,48", help="comma-separated goal counts")
    ap.add_argument("--updates", type=int, default=5000, help="updates per timing (default 5000)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default 5)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "belief_timing.json"),
                    help="write the results as JSON here")
    args = ap.parse_args(argv)

    from hrc_belief.evaluate_belief import time_updates
    from hrc_belief.goal_inference import InferenceParams, fixed_beta_params, warm_up
    from hrc_common.provenance import write_results

    variants = {"tracker": InferenceParams(), "fixed_beta": fixed_beta_params()}
    warm_up(variants["tracker"])
    rows = []
    print(f"{'goals':>5} {'tracker p50 us':>15} {'p99':>8} {'fixed beta p50 us':>18} {'p99':>8} "
          f"{'ratio':>6}")
    for n in [int(x) for x in args.goals.split(",") if x.strip()]:
        runs = {name: [] for name in variants}
        for r in range(args.rounds):
            for name, params in variants.items():
                runs[name].append(time_updates(n, args.updates, seed=r, params=params))
        row = {"goals": n, "hypotheses": len(variants["tracker"].hypotheses)}
        for name, rs in runs.items():
            row[name] = {"p50_us": statistics.median(x["p50_us"] for x in rs),
                         "p99_us": statistics.median(x["p99_us"] for x in rs),
                         "mean_us": statistics.median(x["mean_us"] for x in rs)}
        row["ratio_p50"] = row["tracker"]["p50_us"] / row["fixed_beta"]["p50_us"]
        rows.append(row)
        print(f"{n:5d} {row['tracker']['p50_us']:15.1f} {row['tracker']['p99_us']:8.1f} "
              f"{row['fixed_beta']['p50_us']:18.1f} {row['fixed_beta']['p99_us']:8.1f} "
              f"{row['ratio_p50']:6.2f}")
    write_results(args.out, rows, "scripts/bench_belief.py", argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
