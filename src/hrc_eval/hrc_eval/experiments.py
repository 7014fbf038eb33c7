"""Batch experiments: many seeded headless episodes per algorithm, aggregated.

Episodes are independent, so they go through a `concurrent.futures.Executor`: a process pool
here (`--workers N`), or any executor with the same interface (Ray's and Dask's
`concurrent.futures` adapters) for users who outgrow one machine.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import fields, replace
from pathlib import Path

import numpy as np

from hrc_eval.episode import ALGORITHMS_HEADLESS as ALGORITHMS
from hrc_eval.episode import EpisodeConfig, run_episode
from hrc_common.provenance import provenance
from hrc_eval.paired import format_paired, paired_differences
from hrc_planner.config import PARAMS as PLANNER_PARAMS
from hrc_planner.pomdp.decision_rules import DecisionRules
from hrc_sim.human import HUMAN_PRESETS
from hrc_sim.reaction import REACTION_PRESETS

# DESPOT's decision rules: the runner's --[no-]<rule> flags, described by the planner's spec
DECISION_RULES = {f.name: PLANNER_PARAMS[f.name].description for f in fields(DecisionRules)}

# Hostile humans: hrc_sim's presets of human node parameters; explicit options win.
HUMANS = HUMAN_PRESETS


def episode_seeds(root_seed: int, episodes: int) -> list[int]:
    """Seeds of the episodes of a run: the same for every algorithm (paired comparison)."""
    ss = np.random.SeedSequence(root_seed)
    return [int(s.generate_state(1)[0]) for s in ss.spawn(episodes)]


def parse_seeds(text: str) -> list[int]:
    """'0-19' -> 0..19; '3,5,8' -> [3, 5, 8]; both may be mixed ('0-4,10')."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        if not lo.isdigit() or (sep and not hi.isdigit()):
            raise ValueError(f"--seeds: expected 'A-B' or 'A,B,...' of non-negative integers, got {text!r}")
        out.extend(range(int(lo), int(hi) + 1) if sep else [int(lo)])
    if not out:
        raise ValueError("--seeds: no seed given")
    return out


def parse_assignment(text: str) -> tuple:
    """'NAME=VALUE' -> (NAME, VALUE as YAML reads it), checked against config/planner.yaml."""
    import yaml
    from hrc_planner.config import PARAMS, coerce
    name, sep, value = text.partition("=")
    if not sep or name not in PARAMS:
        raise ValueError(f"--planner-param {text!r}: expected NAME=VALUE with NAME one of "
                         f"config/planner.yaml's parameters")
    return name, coerce(name, yaml.safe_load(value))


def _run(cfg: EpisodeConfig) -> dict:
    return run_episode(cfg).as_dict()


def run_batch(configs: list[EpisodeConfig], executor: Executor | None = None,
              progress: bool = True) -> list[dict]:
    """Run every config; results come back in the order of `configs`."""
    results: list[dict | None] = [None] * len(configs)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(configs), desc="episodes", unit="ep", file=sys.stderr)
    if executor is None:
        for i, cfg in enumerate(configs):
            results[i] = _run(cfg)
            if bar:
                bar.update()
    else:
        futures = {executor.submit(_run, cfg): i for i, cfg in enumerate(configs)}
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
            if bar:
                bar.update()
    if bar:
        bar.close()
    return results  # type: ignore[return-value]


def _stderr(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else 0.0


def aggregate(results: list[dict]) -> dict:
    """Per-algorithm figures (the keys of results.json)."""
    out = {}
    for alg in dict.fromkeys(r["config"]["algorithm"] for r in results):
        rs = [r for r in results if r["config"]["algorithm"] == alg]
        done = [r for r in rs if r["done"]]
        ct = [r["completion_time_s"] for r in done]
        dts = np.concatenate([np.asarray(r["decision_times_s"], float) for r in rs]) if rs else np.zeros(0)
        seps = [r["min_separation_m"] for r in rs if r["min_separation_m"] is not None]
        agents = sorted({a for r in rs for a in r["cans_by_agent"]})
        out[alg] = {
            "episodes": len(rs),
            "done": len(done),
            "completion_time_mean_s": float(np.mean(ct)) if ct else None,
            "completion_time_stderr_s": _stderr(ct) if ct else None,
            "completion_time_median_s": float(np.median(ct)) if ct else None,
            "contacts": int(sum(r["contacts"] for r in rs)),
            "separation_violations": int(sum(r["separation_violations"] for r in rs)),
            "separation_violations_mean": float(np.mean([r["separation_violations"] for r in rs])),
            "min_separation_m": float(min(seps)) if seps else None,
            "brakes_mean": float(np.mean([r["brakes"] for r in rs])),
            "conflicts_mean": float(np.mean([r["conflicts"] for r in rs])),
            "cans_by_agent_mean": {a: float(np.mean([r["cans_by_agent"].get(a, 0) for r in rs]))
                                   for a in agents},
            "decision_time_p50_s": float(np.percentile(dts, 50)) if dts.size else None,
            "decision_time_p99_s": float(np.percentile(dts, 99)) if dts.size else None,
            "wall_time_mean_s": float(np.mean([r["wall_time_s"] for r in rs])),
            # the world's safety functions (missing in results of older runs: 0)
            "contacts_arm_standing": int(sum(r.get("contacts_arm_standing", 0) for r in rs)),
            "protective_stops_mean": float(np.mean([r.get("protective_stops", 0) for r in rs])),
            "speed_reductions_mean": float(np.mean([r.get("speed_reductions", 0) for r in rs])),
            "watchdog": int(sum(r.get("watchdog", 0) for r in rs)),
            "planner_watchdogs": int(sum(r.get("planner_watchdogs", 0) for r in rs)),
            "trials_mean": float(np.mean([r.get("trials_mean", 0.0) for r in rs])),
            "retreats_mean": float(np.mean([r.get("retreats", 0) for r in rs])),
            "human_lost_mean_s": float(np.mean([r.get("human_lost_s", 0.0) for r in rs])),
            "human_lost_stderr_s": _stderr([r.get("human_lost_s", 0.0) for r in rs]),
            "human_waited_mean_s": float(np.mean([r.get("human_waited_s", 0.0) for r in rs])),
            "human_slowed_mean_s": float(np.mean([r.get("human_slowed_s", 0.0) for r in rs])),
            "human_rechosen_mean": float(np.mean([r.get("human_rechosen", 0) for r in rs])),
            "human_avoided_mean": float(np.mean([r.get("human_avoided", 0) for r in rs])),
        }
    return out


def format_table(agg: dict, title: str = "") -> str:
    head = ("algorithm", "eps", "done", "time [s]", "robot cans", "contacts", "sep.viol",
            "min sep [m]", "brakes", "conflicts", "dec p50 [ms]", "dec p99 [ms]",
            "prot. stops", "retreats", "contacts arm standing", "person lost [s]",
            "person waited [s]", "re-chosen")
    rows = []
    for alg, a in agg.items():
        t = (f"{a['completion_time_mean_s']:.2f} +- {a['completion_time_stderr_s']:.2f}"
             if a["completion_time_mean_s"] is not None else "-")
        rows.append((alg, str(a["episodes"]), str(a["done"]), t,
                     f"{a['cans_by_agent_mean'].get('robot', 0):.2f}", str(a["contacts"]),
                     f"{a['separation_violations_mean']:.2f}",
                     "-" if a["min_separation_m"] is None else f"{a['min_separation_m']:.3f}",
                     f"{a['brakes_mean']:.1f}", f"{a['conflicts_mean']:.2f}",
                     f"{1e3 * a['decision_time_p50_s']:.1f}", f"{1e3 * a['decision_time_p99_s']:.1f}",
                     f"{a.get('protective_stops_mean', 0.0):.1f}",
                     f"{a.get('retreats_mean', 0.0):.1f}",
                     str(a.get("contacts_arm_standing", 0)),
                     f"{a.get('human_lost_mean_s', 0.0):.2f}",
                     f"{a.get('human_waited_mean_s', 0.0):.2f}",
                     f"{a.get('human_rechosen_mean', 0.0):.2f}"))
    lines = [f"| {' | '.join(head)} |", "|" + "---|" * len(head)]
    lines += [f"| {' | '.join(r)} |" for r in rows]
    return (f"{title}\n" if title else "") + "\n".join(lines)


def plot(results: list[dict], agg: dict, out_dir: Path) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    algs = list(agg)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    data = [[r["completion_time_s"] for r in results
             if r["config"]["algorithm"] == a and r["done"]] for a in algs]
    axes[0].boxplot(data, tick_labels=algs)
    axes[0].set_ylabel("completion time [s]")
    axes[0].set_title("time to clear the table")
    dts = [1e3 * np.concatenate([np.asarray(r["decision_times_s"]) for r in results
                                 if r["config"]["algorithm"] == a]) for a in algs]
    axes[1].boxplot(dts, tick_labels=algs, showfliers=False)
    axes[1].axhline(100.0, color="r", lw=0.8, ls="--", label="control step")
    axes[1].set_ylabel("decision time [ms]")
    axes[1].legend()
    fig.tight_layout()
    p = out_dir / "experiments.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(str(p))
    return paths


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="run_experiments",
        description="Run seeded headless episodes (world, human, belief and planner cores, no DDS) "
                    "for several algorithms and write DIR/results.json, a table and plots.")
    ap.add_argument("--algorithms", default="despot,predict_then_act,greedy,oracle,clairvoyant",
                    help="comma-separated, from: " + ", ".join(ALGORITHMS) + " (oracle: told "
                         "the true goals; clairvoyant: told the people's future)")
    ap.add_argument("--scenario", default="default", help="scenario name or YAML path")
    ap.add_argument("--episodes", type=int, default=20, help="episodes per algorithm")
    ap.add_argument("--seed", type=int, default=0, help="root seed (episode seeds derive from it)")
    ap.add_argument("--out", default=None, help="output folder (default runs/experiments-<time>)")
    ap.add_argument("--workers", type=int, default=1, help="parallel processes (1: in-process)")
    ap.add_argument("--seeds", default=None,
                    help="explicit episode seeds instead of --episodes/--seed: '0-19' or '3,5,8' "
                         "(run_stack.sh --seed N runs the same episode live)")
    ap.add_argument("--trials-per-step", type=int, default=None,
                    help="DESPOT trial budget per decision (default: the planner node's, "
                         "config/planner.yaml); 0 to use --time-per-step alone")
    ap.add_argument("--time-per-step", type=float, default=0.0,
                    help="DESPOT wall-time cap per decision in s, as the node's time_budget_s "
                         "(default 0: none, so results do not depend on the machine's load)")
    ap.add_argument("--scenarios-k", type=int, default=None, help="DESPOT scenarios K")
    ap.add_argument("--depth", type=int, default=None, help="DESPOT depth")
    ap.add_argument("--pruning", type=float, default=None, help="DESPOT lambda")
    ap.add_argument("--r-hum", type=float, default=None, help="R_hum of the planner's model")
    ap.add_argument("--d-hum", type=float, default=None,
                    help="D_hum of the planner's model, m (default: the scenario's)")
    for name, text in DECISION_RULES.items():   # DESPOT's decision rules: --x/--no-x, --x V
        flag = "--" + name.replace("_", "-")
        typ = PLANNER_PARAMS[name].type
        if typ is bool:
            ap.add_argument(flag, action=argparse.BooleanOptionalAction, default=None, help=text)
        else:
            ap.add_argument(flag, type=typ, default=None, help=text)
    ap.add_argument("--planner-param", "-P", action="append", default=[], metavar="NAME=VALUE",
                    help="any other parameter of config/planner.yaml, e.g. -P num_particles=300")
    ap.add_argument("--decision-delay", type=float, default=None,
                    help="s from a control step to its command taking effect (default: as the "
                         "live node, 0.04 s for the searches (DESPOT, oracle, clairvoyant), 0 for the "
                         "baselines)")
    ap.add_argument("--max-time", type=float, default=EpisodeConfig.max_time_s,
                    help="episode time limit in simulated seconds")
    ap.add_argument("--human-speed", "--hand-speed", dest="human_speed", type=float, default=None,
                    help="hand speed, m/s (default: config/human.yaml's; 'fast': 2.0)")
    ap.add_argument("--human-noise", type=float, default=None)
    ap.add_argument("--erratic", type=float, default=None,
                    help="erratic goal-switch probability per reach (default 0; 'erratic': 0.5)")
    ap.add_argument("--human", choices=sorted(HUMANS), default="nominal",
                    help="human preset: nominal (the planner's model), erratic (goal switches "
                         "mid-reach), fast (2 m/s hands, the planner assumes 0.5), curved "
                         "(minimum-jerk curved reaches that hesitate and double back)")
    ap.add_argument("--human-motion", choices=("straight", "minjerk"), default=None)
    ap.add_argument("--reaction", choices=sorted(REACTION_PRESETS), default=None,
                    help="how the person reacts to the arm (default: config/human.yaml's)")
    ap.add_argument("--hesitate", type=float, default=None,
                    help="minjerk: probability a reach hesitates and doubles back")
    ap.add_argument("--planner-human-speed", type=float, default=None,
                    help="hand speed in the planner's model (default: config/planner.yaml's)")
    ap.add_argument("--no-safety", action="store_true",
                    help="turn off the world's speed and separation monitoring (the planner alone)")
    ap.add_argument("--no-retreat", action="store_true",
                    help="turn off the world's evasive retreat from a closing hand")
    ap.add_argument("--command-timeout", type=float, default=None,
                    help="world dead-man timeout, s (0 = off)")
    ap.add_argument("--safety-human-speed", type=float, default=None,
                    help="K of the protective separation distance, m/s")
    ap.add_argument("--safety-reaction-time", type=float, default=None, help="T_r, s")
    ap.add_argument("--cache-dir", default=None, help="roadmap cache folder")
    ap.add_argument("--no-progress", action="store_true")
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    algs = [a.strip() for a in args.algorithms.split(",") if a.strip()]
    bad = [a for a in algs if a not in ALGORITHMS]
    if bad:
        print(f"run_experiments: unknown algorithm(s) {bad}; choose from {ALGORITHMS}", file=sys.stderr)
        return 2
    if args.episodes < 1:
        print("run_experiments: --episodes must be >= 1", file=sys.stderr)
        return 2
    out = Path(args.out or f"runs/experiments-{time.strftime('%Y%m%d-%H%M%S')}")
    out.mkdir(parents=True, exist_ok=True)
    def given(pairs):
        return {name: value for name, value in pairs if value is not None}

    human = {**HUMANS[args.human],
             **given([("speed", args.human_speed), ("noise", args.human_noise),
                      ("erratic_switch_prob", args.erratic), ("motion", args.human_motion),
                      ("hesitate_prob", args.hesitate), ("reaction", args.reaction)])}
    world = given([("safety_enabled", False if args.no_safety else None),
                   ("retreat_enabled", False if args.no_retreat else None),
                   ("command_timeout_s", args.command_timeout),
                   ("safety_human_speed", args.safety_human_speed),
                   ("safety_reaction_time", args.safety_reaction_time)])
    planner = given([("trials_per_step", args.trials_per_step),
                     ("time_budget_s", args.time_per_step), ("num_scenarios", args.scenarios_k),
                     ("search_depth", args.depth), ("pruning", args.pruning),
                     ("r_hum", args.r_hum), ("d_hum", args.d_hum),
                     ("model_human_speed", args.planner_human_speed)]
                    + [(name, getattr(args, name)) for name in DECISION_RULES])
    try:
        planner.update(parse_assignment(a) for a in args.planner_param)
        seeds = parse_seeds(args.seeds) if args.seeds else episode_seeds(args.seed, args.episodes)
    except ValueError as err:
        print(f"run_experiments: {err}", file=sys.stderr)
        return 2
    base = EpisodeConfig(scenario=args.scenario, max_time_s=args.max_time,
                         decision_delay_s=args.decision_delay, cache_dir=args.cache_dir,
                         planner=planner, human=human, world=world)
    try:
        base.planner_config(), base.human_values(), base.world_values()
    except ValueError as err:
        print(f"run_experiments: {err}", file=sys.stderr)
        return 2
    args.episodes = len(seeds)
    configs = [replace(base, algorithm=a, seed=s) for a in algs for s in seeds]
    # Build (or load) the roadmap once before forking workers.
    from hrc_eval.episode import get_setup
    get_setup(base)
    t0 = time.perf_counter()
    if args.workers > 1:
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            results = run_batch(configs, ex, progress=not args.no_progress)
    else:
        results = run_batch(configs, None, progress=not args.no_progress)
    agg = aggregate(results)
    reference = "greedy" if "greedy" in agg else next(iter(agg))
    paired = paired_differences(results, reference)
    table = format_table(agg, f"scenario {args.scenario}, {args.episodes} episodes per algorithm, "
                              f"seed {args.seed}, human {args.human}, reaction "
                              f"{base.human_values()['reaction']}, safety layer "
                              f"{'off' if args.no_safety else 'on'}"
                              f"{'' if args.no_safety or not args.no_retreat else ', no retreat'}")
    doc = {"scenario": args.scenario, "episodes_per_algorithm": args.episodes, "seed": args.seed,
           "human": args.human, "safety": not args.no_safety,
           "reaction": base.human_values()["reaction"],
           "config": {k: v for k, v in base.as_dict().items() if k not in ("algorithm", "seed")},
           "planner_config": {k: v for k, v in base.planner_config().as_dict().items()
                              if k not in ("algorithm", "seed")},
           "seeds": seeds,
           "provenance": provenance(["run_experiments", *(sys.argv[1:] if argv is None else argv)]),
           "wall_time_s": time.perf_counter() - t0, "algorithms": agg, "paired": paired,
           "episodes": results}
    doc.update(agg)  # per-algorithm keys at the top level too
    (out / "results.json").write_text(json.dumps(doc, indent=1))
    # the same without the episodes: small enough to keep beside a README (scripts/results_table.py)
    summary = {k: v for k, v in doc.items() if k not in ("episodes",) and k not in agg}
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    if paired:
        table += "\n\n" + format_paired(paired)
    (out / "table.md").write_text(table + "\n")
    plot(results, agg, out)
    print(table)
    print(f"wrote {out / 'results.json'}")
    print(json.dumps({a: {k: v for k, v in agg[a].items() if not isinstance(v, dict)} for a in agg}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
