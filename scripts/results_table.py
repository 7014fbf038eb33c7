#!/usr/bin/env python3
"""README results tables, generated from results JSON files (never typed by hand).

A README marks each table with the file it comes from:

    <!-- results: docs/results/closed_loop_default.json -->
    ... the table, the command and the commit that made it ...
    <!-- /results -->

`--write FILE.md ...` regenerates every such block; `--check FILE.md ...` exits 1 when one
differs from what its JSON gives (a test runs it over the READMEs). Understands the summary of
`run_experiments` (`summary.json` or `results.json`), and the JSON of `scripts/bench_live.py`,
`scripts/bench_sim.py`, `scripts/bench_motion.py` and `evaluate_belief` (collected in
`docs/results/belief.json`).

    .venv/bin/python scripts/results_table.py --write README.md src/*/README.md
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- results: (?P<path>\S+) -->\n)(?P<body>.*?)(<!-- /results -->)", re.S)


def _t(mean, se):
    return "-" if mean is None else f"{mean:.2f} +- {se:.2f}"


def _ms(x):
    return "-" if x is None else f"{1e3 * x:.1f}"


def _f(x):
    return "-" if x is None else f"{x:.2f}"


def experiments_table(doc: dict) -> list[str]:
    """The runner's per-algorithm table and the paired differences against greedy; the
    person's columns are '-' in runs that predate them."""
    head = ("algorithm", "done", "time [s]", "robot cans", "contacts", "sep. viol.", "min sep [m]",
            "brakes", "conflicts", "dec p50 [ms]", "dec p99 [ms]", "retreats", "person lost [s]",
            "person waited [s]", "re-chosen")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for alg, a in doc["algorithms"].items():
        lines.append("| " + " | ".join([
            alg, str(a.get("done", "-")), _t(a["completion_time_mean_s"], a["completion_time_stderr_s"]),
            f"{a['cans_by_agent_mean'].get('robot', 0):.2f}", str(a["contacts"]),
            f"{a['separation_violations_mean']:.2f}",
            "-" if a["min_separation_m"] is None else f"{a['min_separation_m']:.3f}",
            f"{a['brakes_mean']:.1f}", f"{a['conflicts_mean']:.2f}",
            _ms(a["decision_time_p50_s"]), _ms(a["decision_time_p99_s"]),
            f"{a.get('retreats_mean', 0.0):.1f}", _f(a.get("human_lost_mean_s")),
            _f(a.get("human_waited_mean_s")), _f(a.get("human_rechosen_mean"))]) + " |")
    if doc.get("reaction"):
        lines.insert(0, f"Person: `{doc.get('human', 'nominal')}` hand, `{doc['reaction']}` "
                        "reaction to the arm.\n")
    paired = doc.get("paired") or {}
    if paired:
        lines.append("")
        parts = [f"{alg} {p['mean_s']:+.2f} +- {p['stderr_s']:.2f} s (faster in {p['faster']} of "
                 f"{p['episodes']})" for alg, p in paired.items()]
        ref = next(iter(paired.values()))["reference"]
        lines.append(f"Paired against {ref} on the same seeds: " + "; ".join(parts) + ".")
    return lines


def live_table(doc: dict) -> list[str]:
    """bench_live's live-against-headless table."""
    head = ("algorithm", "loop", "time [s]", "robot cans", "brakes", "watchdog firings",
            "dec p50 [ms]", "dec p99 [ms]", "trials", "contacts")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    notes = []
    for alg, a in doc["algorithms"].items():
        for loop in ("live", "headless"):
            s = a[loop]
            lines.append("| " + " | ".join([
                alg, loop, _t(s["completion_time_mean_s"], s["completion_time_stderr_s"]),
                f"{s['robot_cans_mean']:.2f}", f"{s['brakes_mean']:.1f}", str(s["watchdog_firings"]),
                "-" if s["decision_p50_ms"] is None else f"{s['decision_p50_ms']:.1f}",
                "-" if s["decision_p99_ms"] is None else f"{s['decision_p99_ms']:.1f}",
                f"{s.get('trials_mean', 0.0):.1f}", str(s["contacts"])]) + " |")
        p, h = a["live_minus_headless"], a["headless"]["completion_time_mean_s"]
        if p["mean_s"] is not None:
            notes.append(f"{alg} {p['mean_s']:+.2f} +- {p['stderr_s']:.2f} s "
                         f"({100 * p['mean_s'] / h:+.1f} %)")
    lines += ["", "Live minus headless, paired per seed: " + "; ".join(notes) + "."]
    return lines


def sim_table(doc: dict) -> list[str]:
    """scripts/bench_sim.py's headless world + human figures per scenario."""
    head = ("scenario", "cans", "humans", "done", "completion [s]", "steps/s", "wall per episode [s]",
            "min hand-arm distance [m]")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in doc["results"]:
        lines.append("| " + " | ".join([
            r["scenario"], str(r["cans"]), str(r["humans"]), f"{r['done']}/{r['episodes']}",
            f"{r['completion_time_mean_s']:.2f} +- {r['completion_time_std_s']:.2f} (sd)",
            f"{r['steps_per_s']:.0f}", f"{r['episode_wall_mean_s']:.2f}",
            f"{r['min_separation_m']:.3f}"]) + " |")
    return lines


def motion_table(doc: dict) -> list[str]:
    """scripts/bench_motion.py: the arm alone against the time-optimal references, and the
    model-versus-world arrival error."""
    head = ("scenario", "alone [s]", "speed p50", "speed p90", "TOPP-RA between cans [s] (p50)",
            "alone / that", "TOPP-RA stop at nodes [s] (p50)", "TOPP-RA through nodes [s] (p50)",
            "arrival error p50 / p90 / max")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in doc["results"]:
        a = r["arrival"]
        lines.append("| " + " | ".join([
            r["scenario"], f"{r['completion_time_mean_s']:.2f}",
            f"{r['speed_fraction_p50_mean']:.2f}", f"{r['speed_fraction_p90_mean']:.2f}",
            f"{r['bound_between_cans_mean_s']:.2f} "
            f"({r['bound_between_cans_speed_fraction_p50_mean']:.2f})",
            f"{r['completion_time_mean_s'] / r['bound_between_cans_mean_s']:.2f}",
            f"{r['bound_stop_at_nodes_mean_s']:.2f} "
            f"({r['bound_stop_at_nodes_speed_fraction_p50_mean']:.2f})",
            f"{r['bound_through_nodes_mean_s']:.2f} "
            f"({r['bound_through_nodes_speed_fraction_p50_mean']:.2f})",
            f"{100 * a['step_abs_p50']:.1f} / {100 * a['step_abs_p90']:.1f} / "
            f"{100 * a['step_abs_max']:.1f} %"]) + " |")
    moves = doc["results"][0]["arrival"]["moves"] if doc["results"] else 0
    lines += ["", f"Speeds are the fastest joint's, as a fraction of its limit, while the arm "
                  f"moves; the arrival error is |model - world| / world over {moves} random "
                  f"moves per scenario (the model's whole control steps against the world's "
                  f"tracker)."]
    return lines


def belief_table(doc: dict) -> list[str]:
    """evaluate_belief: log-loss, calibration error and half-path accuracy per scenario, human
    preset and hand noise, for the tracker, its fixed-beta variant and the two baselines."""
    head = ("scenario", "human", "noise", "tracker log-loss", "ECE", "half path",
            "fixed beta log-loss", "ECE", "nearest", "direction")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for ev in doc["evaluations"]:
        ms = ev["methods"]
        tr, fb = ms["tracker"], ms["fixed_beta"]
        best = min(ms["nearest"]["log_loss"], ms["direction"]["log_loss"])
        ll = f"{tr['log_loss']:.3f}"
        lines.append("| " + " | ".join([
            f"{ev['scenario']} ({ev['goals']})", ev.get("human", "nominal"), f"{ev['noise']:g}",
            f"**{ll}**" if tr["log_loss"] < best else ll, f"{tr['ece']:.3f}",
            f"{tr['half_path_accuracy']:.3f}", f"{fb['log_loss']:.3f}", f"{fb['ece']:.3f}",
            f"{ms['nearest']['log_loss']:.3f}", f"{ms['direction']['log_loss']:.3f}"]) + " |")
    t = [ev["timing"] for ev in doc["evaluations"]]
    p50 = sorted(x["p50_us"] for x in t)
    lines += ["", f"Bold: below both baselines (whose sharpness is fitted on the evaluation data "
                  f"itself). ECE: expected calibration error of the most likely goal. Update with "
                  f"24 goals: median {p50[len(p50) // 2]:.1f} us (medians of {len(t)} runs: "
                  f"{p50[0]:.1f} to {p50[-1]:.1f} us)."]
    return lines


def paired_table(doc: dict) -> list[str]:
    """scripts/paired_runs.py: two runs paired per seed (the safety layer on against off)."""
    a, b = doc["first"], doc["second"]
    head = ("case", "pairs", f"{a}: time [s]", f"{b}: time [s]", f"{a} - {b} [s]",
            f"hand contacts, {a}", f"hand contacts, {b}")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, c in doc["paired_runs"].items():
        lines.append("| " + " | ".join([
            label, str(c["pairs"]), f"{c['first_mean_s']:.2f}", f"{c['second_mean_s']:.2f}",
            f"{c['difference_mean_s']:+.2f} +- {c['difference_stderr_s']:.2f}",
            str(c["first_contacts"]), str(c["second_contacts"])]) + " |")
    lines += ["", f"{doc['algorithm']}; the episodes of both runs with the same seed, paired."]
    return lines


def render(path: Path) -> str:
    doc = json.loads(path.read_text())
    if "paired_runs" in doc:
        lines = paired_table(doc)
    elif "evaluations" in doc:
        lines = belief_table(doc)
    elif "results" in doc and doc["results"] and "arrival" in doc["results"][0]:
        lines = motion_table(doc)
    elif "results" in doc:
        lines = sim_table(doc)
    elif all("live" in a for a in doc["algorithms"].values()):
        lines = live_table(doc)
    else:
        lines = experiments_table(doc)
    prov = doc.get("provenance") or {}
    source = f"`{path.relative_to(ROOT)}`" if path.is_relative_to(ROOT) else f"`{path}`"
    load = ", ".join(str(x) for x in prov.get("loadavg") or [])
    lines += ["", f"Made by `{prov.get('command', '?')}` at commit {prov.get('commit') or '?'}, "
                  f"{prov.get('date', '?')}{f' (load average {load})' if load else ''}; data {source}, "
                  f"table by `scripts/results_table.py`."]
    return "\n".join(lines) + "\n"


def process(md: Path, write: bool) -> bool:
    """True when every block of `md` is what its JSON gives (after writing, when `write`)."""
    text = md.read_text()
    ok = True

    def sub(m):
        nonlocal ok
        body = render(ROOT / m.group("path"))
        if body != m.group("body"):
            ok = False
        return m.group(1) + body + m.group(4)

    new = BLOCK.sub(sub, text)
    if write and new != text:
        md.write_text(new)
    return ok


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true", help="regenerate the blocks in place")
    mode.add_argument("--check", action="store_true", help="exit 1 when a block is out of date")
    mode.add_argument("--print", dest="show", metavar="JSON", help="print the table of one file")
    ap.add_argument("files", nargs="*", help="Markdown files with results blocks")
    args = ap.parse_args(argv)
    if args.show:
        print(render(Path(args.show).resolve()), end="")
        return 0
    stale = [str(f) for f in args.files if not process(Path(f).resolve(), args.write)]
    if args.check and stale:
        print("results tables out of date (scripts/results_table.py --write): " + ", ".join(stale),
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
