#!/usr/bin/env python3
"""scripts/bench_sim.py: headless world + human speed and episode figures per scenario (table + JSON).

Runs `hrc_sim.world_episode.run_world_episode` (the arm idle, the human model's defaults) for several seeds per scenario
and reports simulation steps per second of wall time, completion time and the minimum
hand-arm distance. A benchmark script, not a timed test: the figures depend on the machine.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _pkg in ("hrc_common", "hrc_prm", "hrc_sim"):   # the pure-Python cores, from the source tree
    sys.path.insert(0, str(ROOT / "src" / _pkg))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/bench_sim.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default="default,cans12,cans24,two_humans",
                    help="comma-separated scenario names or paths")
    ap.add_argument("--seeds", type=int, default=10, help="episodes per scenario (seeds 0..N-1)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "sim.json"),
                    help="write the results as JSON here")
    args = ap.parse_args(argv)

    from hrc_prm.scenario import load_scenario
    from hrc_sim.world_episode import run_world_episode

    rows = []
    for name in [s.strip() for s in args.scenarios.split(",") if s.strip()]:
        scenario = load_scenario(name)
        times, walls, steps, seps, done = [], [], 0, [], 0
        for seed in range(args.seeds):
            t0 = time.perf_counter()
            ep = run_world_episode(scenario, seed=seed)
            walls.append(time.perf_counter() - t0)
            s = ep.summary
            done += bool(s["done"])
            if s["completion_time_s"] is not None:
                times.append(s["completion_time_s"])
            steps += round(s["elapsed_s"] / 0.01)
            seps.append(s["min_separation_m"])
        rows.append({
            "scenario": scenario.name, "cans": len(scenario.cans), "humans": len(scenario.humans),
            "episodes": args.seeds, "done": done,
            "completion_time_mean_s": statistics.fmean(times) if times else None,
            "completion_time_std_s": statistics.pstdev(times) if len(times) > 1 else 0.0,
            "completion_time_min_s": min(times) if times else None,
            "completion_time_max_s": max(times) if times else None,
            "steps_per_s": steps / sum(walls),
            "episode_wall_mean_s": statistics.fmean(walls),
            "min_separation_m": min(seps),
        })
    print(f"{'scenario':<12}{'cans':>5}{'hum':>4}{'done':>6}{'completion s':>18}"
          f"{'steps/s':>9}{'wall/ep s':>10}{'min sep m':>10}")
    for r in rows:
        ct = (f"{r['completion_time_mean_s']:.2f} +- {r['completion_time_std_s']:.2f}"
              if r["completion_time_mean_s"] is not None else "n/a")
        print(f"{r['scenario']:<12}{r['cans']:>5}{r['humans']:>4}{r['done']:>3}/{r['episodes']:<2}"
              f"{ct:>18}{r['steps_per_s']:>9.0f}{r['episode_wall_mean_s']:>10.2f}"
              f"{r['min_separation_m']:>10.3f}")
    from hrc_common.provenance import write_results
    write_results(args.out, rows, "scripts/bench_sim.py", argv, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
