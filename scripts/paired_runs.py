#!/usr/bin/env python3
"""Pair two run_experiments runs episode by episode (the same seeds), for example the safety
layer on against off, and write the differences as JSON for scripts/results_table.py.

    scripts/paired_runs.py --case erratic bench/results/erratic-on bench/results/erratic-off \
        --case fast bench/results/fast-on bench/results/fast-off --out docs/results/layer_cost.json

Each case pairs the episodes of one algorithm (--algorithm, default despot) whose seeds are in
both runs' results.json; it gives the mean completion times, the paired difference (first
minus second) with its standard error, and the hand contacts of either run on those seeds.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from hrc_common.provenance import provenance
from hrc_eval.paired import completion_times, paired_differences


def episodes(run: Path, algorithm: str) -> dict[int, dict]:
    """{seed: episode} of `algorithm` in run/results.json."""
    doc = json.loads((run / "results.json").read_text())
    return {int(e["config"]["seed"]): e for e in doc["episodes"]
            if e["config"]["algorithm"] == algorithm}


def pair(first: dict[int, dict], second: dict[int, dict]) -> dict:
    """The paired comparison (hrc_eval.paired) over the seeds that both runs finished."""
    seeds = [s for s in first if s in second and first[s]["done"] and second[s]["done"]]
    runs = [{**first[s], "config": {"algorithm": "first", "seed": s}} for s in seeds] + \
           [{**second[s], "config": {"algorithm": "second", "seed": s}} for s in seeds]
    d = paired_differences(runs, "second").get("first", {})
    times = completion_times(runs)
    n = len(seeds)
    return {"pairs": n, "seeds": seeds,
            "first_mean_s": sum(times["first"].values()) / n if n else math.nan,
            "second_mean_s": sum(times["second"].values()) / n if n else math.nan,
            "difference_mean_s": d.get("mean_s", math.nan),
            "difference_stderr_s": d.get("stderr_s", math.nan) if n > 1 else math.nan,
            "first_contacts": sum(first[s]["contacts"] for s in seeds),
            "second_contacts": sum(second[s]["contacts"] for s in seeds),
            "not_done": sum(1 for s in first if s in second) - n}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", nargs=3, action="append", required=True,
                    metavar=("LABEL", "FIRST_DIR", "SECOND_DIR"),
                    help="a label and two run_experiments output folders (first minus second)")
    ap.add_argument("--algorithm", default="despot", help="the algorithm to pair (default despot)")
    ap.add_argument("--first", default="layer on", help="what the first runs are (a column name)")
    ap.add_argument("--second", default="layer off", help="what the second runs are")
    ap.add_argument("--out", type=Path, required=True, help="the JSON to write")
    args = ap.parse_args(argv)
    cases = {}
    for label, first, second in args.case:
        try:
            cases[label] = pair(episodes(Path(first), args.algorithm),
                                episodes(Path(second), args.algorithm))
        except (OSError, KeyError, ValueError) as err:
            print(f"paired_runs: case {label!r}: cannot read the runs: {err}", file=sys.stderr)
            return 2
        if cases[label]["pairs"] == 0:
            print(f"paired_runs: case {label!r}: the runs share no finished seed", file=sys.stderr)
            return 2
    doc = {"paired_runs": cases, "algorithm": args.algorithm, "first": args.first,
           "second": args.second,
           "provenance": provenance(["scripts/paired_runs.py", *(sys.argv[1:] if argv is None else argv)])}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    for label, c in cases.items():
        print(f"{label:12s} {c['pairs']:3d} pairs  {c['first_mean_s']:.2f} - {c['second_mean_s']:.2f} = "
              f"{c['difference_mean_s']:+.2f} +- {c['difference_stderr_s']:.2f} s  contacts "
              f"{c['first_contacts']} / {c['second_contacts']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
