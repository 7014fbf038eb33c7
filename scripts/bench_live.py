#!/usr/bin/env python3
"""The same seeds live and headless: does the live graph do what the runner measures?

For each algorithm and seed, runs the whole stack over DDS (`scripts/run_stack.sh --seed N`,
the shipped configuration, one run at a time) and the headless runner's episode with the
same seed (`run_experiments --seeds`), then prints a paired table (completion time, robot
cans, brakes, watchdog firings, decision p50/p99, contacts, clean stops) and writes JSON.

    .venv/bin/python scripts/bench_live.py --seeds 0-19 --algorithms despot,greedy
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def live_run(alg: str, seed: int, scenario: str, out: Path, record: bool, timeout: float) -> dict:
    cmd = [str(ROOT / "scripts" / "run_stack.sh"), "--skip-setup", "--scenario", scenario,
           "--seed", str(seed), "--algorithm", alg, "--out", str(out), "--timeout", str(timeout)]
    if not record:
        cmd.append("--no-record")
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    try:
        s = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        s = {"done": False, "status": f"no summary (exit {proc.returncode})"}
    planner = s.get("planner") or {}
    try:
        ps = json.loads((out / "planner_summary.json").read_text())
    except (OSError, ValueError):
        ps = {}
    ev = s.get("safety_events") or {}
    return {"seed": seed, "done": bool(s.get("done")), "completion_time_s": s.get("completion_time_s"),
            "robot_cans": (s.get("cans_by_agent") or {}).get("robot", 0),
            "brakes": planner.get("brakes", 0) or 0,
            "watchdog_firings": (planner.get("watchdog_firings") or 0) + (ev.get("watchdog") or 0),
            "contacts": ev.get("contacts", 0), "decision_times_s": ps.get("decision_times_s", []),
            "trials": ps.get("trials", []),
            "exit_codes": s.get("exit_codes", {}), "log_errors": s.get("log_errors", {}),
            "ready_wait_s": s.get("ready_wait_s"), "status": s.get("status"),
            "wall_s": time.monotonic() - t0}


def headless_runs(alg: str, seeds: list[int], scenario: str) -> list[dict]:
    from hrc_eval.episode import EpisodeConfig, run_episode
    out = []
    for seed in seeds:
        r = run_episode(EpisodeConfig(scenario=scenario, algorithm=alg, seed=seed))
        out.append({"seed": seed, "done": r.done, "completion_time_s": r.completion_time_s,
                    "robot_cans": r.cans_by_agent.get("robot", 0), "brakes": r.brakes,
                    "watchdog_firings": r.planner_watchdogs + r.watchdog, "contacts": r.contacts,
                    "decision_times_s": r.decision_times_s, "trials_mean": r.trials_mean})
    return out


def summarise(runs: list[dict]) -> dict:
    ct = [r["completion_time_s"] for r in runs if r["done"]]
    dts = np.concatenate([np.asarray(r["decision_times_s"], float) for r in runs]) if runs else np.zeros(0)
    return {"episodes": len(runs), "done": len(ct),
            "completion_time_mean_s": float(np.mean(ct)) if ct else None,
            "completion_time_stderr_s": float(np.std(ct, ddof=1) / math.sqrt(len(ct))) if len(ct) > 1 else 0.0,
            "robot_cans_mean": float(np.mean([r["robot_cans"] for r in runs])),
            "brakes_mean": float(np.mean([r["brakes"] for r in runs])),
            "watchdog_firings": int(sum(r["watchdog_firings"] for r in runs)),
            "contacts": int(sum(r["contacts"] for r in runs)),
            "trials_mean": float(np.mean([np.mean(r["trials"]) if "trials" in r and r["trials"]
                                          else r.get("trials_mean", 0.0) for r in runs])),
            "decision_p50_ms": float(np.percentile(dts, 50) * 1e3) if dts.size else None,
            "decision_p99_ms": float(np.percentile(dts, 99) * 1e3) if dts.size else None}


def paired(live: list[dict], headless: list[dict]) -> dict:
    h = {r["seed"]: r for r in headless}
    d = [r["completion_time_s"] - h[r["seed"]]["completion_time_s"] for r in live
         if r["done"] and h.get(r["seed"], {}).get("done")]
    return {"pairs": len(d), "mean_s": float(np.mean(d)) if d else None,
            "stderr_s": float(np.std(d, ddof=1) / math.sqrt(len(d))) if len(d) > 1 else 0.0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--algorithms", default="despot,greedy")
    ap.add_argument("--seeds", default="0-19", help="'0-19' or '3,5,8'")
    ap.add_argument("--no-record", action="store_true", help="live runs without the recorder")
    ap.add_argument("--timeout", type=float, default=120.0, help="per live run, s")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "live.json"))
    ap.add_argument("--runs", default=None, help="folder for the live runs (default: a temporary one)")
    args = ap.parse_args(argv)

    from hrc_eval.experiments import parse_seeds
    seeds = parse_seeds(args.seeds)
    algs = [a for a in args.algorithms.split(",") if a]
    runs_dir = Path(args.runs or f"/tmp/hrc-bench-live-{os.getpid()}")
    from hrc_common.provenance import provenance
    doc = {"scenario": args.scenario, "seeds": seeds, "record": not args.no_record,
           "provenance": provenance(["scripts/bench_live.py", *(sys.argv[1:] if argv is None else argv)]),
           "loadavg_start": os.getloadavg(), "algorithms": {}}
    for alg in algs:
        live = []
        for seed in seeds:
            r = live_run(alg, seed, args.scenario, runs_dir / alg / str(seed), not args.no_record,
                         args.timeout)
            live.append(r)
            print(f"live {alg} seed {seed}: {r['status']}, {r['completion_time_s']} s, "
                  f"watchdogs {r['watchdog_firings']}, exits {r['exit_codes']}", file=sys.stderr, flush=True)
        headless = headless_runs(alg, seeds, args.scenario)
        doc["algorithms"][alg] = {"live": summarise(live), "headless": summarise(headless),
                                  "live_minus_headless": paired(live, headless),
                                  "unclean_stops": sum(1 for r in live if any(r["exit_codes"].values())
                                                       or r["log_errors"]),
                                  "live_runs": live, "headless_runs": headless}
    doc["loadavg_end"] = os.getloadavg()
    head = ("algorithm", "loop", "eps", "done", "time [s]", "robot cans", "brakes", "watchdogs",
            "dec p50 [ms]", "dec p99 [ms]", "trials", "contacts")
    lines = [f"scenario {args.scenario}, seeds {args.seeds}, safety layer on (shipped configuration)",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for alg, a in doc["algorithms"].items():
        for loop in ("live", "headless"):
            s = a[loop]
            t = "-" if s["completion_time_mean_s"] is None else \
                f"{s['completion_time_mean_s']:.2f} +- {s['completion_time_stderr_s']:.2f}"
            lines.append("| " + " | ".join([
                alg, loop, str(s["episodes"]), str(s["done"]), t, f"{s['robot_cans_mean']:.2f}",
                f"{s['brakes_mean']:.1f}", str(s["watchdog_firings"]),
                "-" if s["decision_p50_ms"] is None else f"{s['decision_p50_ms']:.1f}",
                "-" if s["decision_p99_ms"] is None else f"{s['decision_p99_ms']:.1f}",
                f"{s['trials_mean']:.1f}", str(s["contacts"])]) + " |")
    lines.append("")
    for alg, a in doc["algorithms"].items():
        p, h = a["live_minus_headless"], a["headless"]["completion_time_mean_s"]
        rel = f" ({100 * p['mean_s'] / h:+.1f} %)" if p["mean_s"] is not None and h else ""
        lines.append(f"{alg}: live - headless, paired over {p['pairs']} seeds: "
                     f"{p['mean_s']:+.2f} +- {p['stderr_s']:.2f} s{rel}; live runs that did not "
                     f"stop cleanly: {a['unclean_stops']}" if p["mean_s"] is not None else
                     f"{alg}: no pairs")
    table = "\n".join(lines)
    doc["table"] = table
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1))
    print(table)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
