"""`evaluate BAG... [--out DIR]`: the experiment runner's metrics and belief quality of
recorded runs, from the bags alone (no ROS needed).

One bag: DIR/report.md, DIR/metrics.json (the runner's keys plus belief_accuracy) and the
plots (belief.png, separation.png, joints.png, map.png). Several bags: DIR/<bag name>/ for each
and DIR/report.md + DIR/metrics.json with the comparison table.
Exit status: 0 done (a bag lacking topics is evaluated as far as it goes, with a message naming
them), 1 when a bag lacks every topic the metrics need (or --strict and topics are missing),
2 on bad usage (e.g. a bag path that does not exist).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="evaluate", description=__doc__.split("\n\n")[0],
                                 epilog="\n\n".join(__doc__.split("\n\n")[1:]),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bags", nargs="+", metavar="BAG", help="bag directory (or .mcap file)")
    ap.add_argument("--out", default=None, help="output folder (default: <first bag>/eval)")
    ap.add_argument("--scenario", default=None,
                    help="scenario name or YAML (default: the one the bag's /scene names)")
    ap.add_argument("--strict", action="store_true", help="exit 1 when a bag lacks any topic")
    ap.add_argument("--json", action="store_true", help="print the metrics as one JSON line")
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from hrc_eval.bag_eval import comparison_table, evaluate_bag, summary_lines, write_report

    for b in args.bags:
        if not Path(b).exists():
            print(f"evaluate: bag {b} does not exist", file=sys.stderr)
            return 2
    out = Path(args.out) if args.out else Path(args.bags[0]) / "eval"
    evals = []
    status = 0
    for b in args.bags:
        try:
            ev = evaluate_bag(b, scenario=args.scenario)
        except (FileNotFoundError, ValueError) as err:
            print(f"evaluate: {b}: {err}", file=sys.stderr)
            return 2
        for n in ev.messages:
            print(f"evaluate: {Path(b).name}: {n}", file=sys.stderr)
        core = {"/task_status", "/joint_states", "/safety/events", "/planner/status"}
        if core <= set(ev.missing_topics) or (args.strict and ev.missing_topics):
            status = 1
        evals.append(ev)
    if len(evals) == 1:
        files = write_report(evals[0], out)
    else:
        files = []
        names = []
        for ev in evals:
            name = Path(ev.bag).name
            while name in names:
                name += "_"
            names.append(name)
            files += write_report(ev, out / name)
        table = comparison_table(evals)
        (out / "report.md").write_text("# Comparison\n\n" + table + "\n\n"
                                       + "\n".join(f"- [{n}]({n}/report.md)" for n in names) + "\n")
        (out / "metrics.json").write_text(json.dumps(
            {n: ev.metrics for n, ev in zip(names, evals)}, indent=1, default=float))
        files = [out / "report.md", out / "metrics.json"] + files
    for ev in evals:
        print(f"== {ev.bag}" + (" (truncated)" if ev.truncated else ""))
        for line in summary_lines(ev.metrics):
            print("  " + line)
    if len(evals) > 1:
        print(comparison_table(evals))
    print(f"report: {out / 'report.md'}")
    print(f"metrics: {out / 'metrics.json'}")
    if args.json:
        print(json.dumps(evals[0].metrics if len(evals) == 1 else
                         {Path(e.bag).name: e.metrics for e in evals}, default=float))
    return status


if __name__ == "__main__":
    sys.exit(main())
