#!/usr/bin/env python3
"""Where the live planner's CPU goes: py-spy on the planner node (and its search worker)
during a `run_stack.sh` episode, summarised by what the samples were doing.

Starts `scripts/run_stack.sh --seed N` (no recorder unless --record), attaches
`py-spy record --subprocesses` to the planner once it is ready, and prints the share of the
running samples per process and per activity: the search (`decide`), the executor's own
work (waiting, building wait sets, dispatch), the input callbacks, the watchdog, the control
step, publishing. Writes the raw py-spy stacks and a JSON summary.

    .venv/bin/python scripts/profile_planner.py --seed 6 --duration 6 --out bench/results/profile_planner.json
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# activity: substrings of a frame that mark it; the first activity with a matching frame wins
ACTIVITIES = [
    ("search (decide)", ("decide (", "Despot.search (")),
    ("input callbacks", ("on_joints (", "on_joint_state (", "on_hand (", "on_belief (", "on_scene (")),
    ("watchdog", ("watchdog (", "on_watchdog (", "stale_reason (")),
    ("control step", ("_tick (", "on_tick (", "tick (", "on_result (", "complete (")),
    ("publishing", ("publish (", "publish_diagnostics (")),
    ("pipe to the worker", ("Connection._recv", "Connection._send")),
    ("executor", ("run_node (", "spin_once (", "_wait_for_ready_callbacks (", "spin (")),
]


def categorise(stack: str) -> str:
    for name, keys in ACTIVITIES:
        if any(k in stack for k in keys):
            return name
    return "other"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=6)
    ap.add_argument("--algorithm", default="despot")
    ap.add_argument("--duration", type=int, default=6, help="seconds of sampling")
    ap.add_argument("--rate", type=int, default=200, help="samples per second")
    ap.add_argument("--record", action="store_true", help="run the recorder too")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "profile_planner.json"))
    args = ap.parse_args(argv)
    pyspy = shutil.which("py-spy") or str(Path(sys.executable).parent / "py-spy")
    if not Path(pyspy).exists():
        print("profile_planner: py-spy not found (it is in requirements.txt: scripts/setup.sh)",
              file=sys.stderr)
        return 2
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    run_dir = out.parent / f"profile-run-{os.getpid()}"
    cmd = [str(ROOT / "scripts" / "run_stack.sh"), "--skip-setup", "--seed", str(args.seed),
           "--algorithm", args.algorithm, "--out", str(run_dir)]
    if not args.record:
        cmd.append("--no-record")
    stack = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    log = run_dir / "logs" / "planner.log"
    deadline = time.monotonic() + 120
    pid = None
    while time.monotonic() < deadline and pid is None:
        time.sleep(0.1)
        if log.exists() and "ready" in log.read_text(errors="replace"):
            found = subprocess.run(["pgrep", "-f", "lib/hrc_planner/planner"], capture_output=True, text=True)
            pids = [int(p) for p in found.stdout.split()]
            pid = min(pids) if pids else None
    if pid is None:
        stack.terminate()
        print("profile_planner: the planner did not come up", file=sys.stderr)
        return 1
    raw = out.with_suffix(".stacks.txt")
    spy = subprocess.run([pyspy, "record", "-p", str(pid), "-d", str(int(round(args.duration))), "-r", str(args.rate),
                          "--subprocesses", "--threads", "-f", "raw", "-o", str(raw), "--nonblocking"],
                         capture_output=True, text=True)
    stack.wait()
    if not raw.exists():
        print(f"profile_planner: py-spy wrote nothing (pid {pid}):\n{spy.stdout}{spy.stderr}",
              file=sys.stderr)
        return 1
    by_proc, by_act = Counter(), Counter()
    total = 0
    for line in raw.read_text().splitlines():
        m = re.match(r"(.*) (\d+)$", line)
        if not m:
            continue
        stack_text, n = m.group(1), int(m.group(2))
        proc = "search worker" if "spawn_main" in stack_text else "planner node"
        act = categorise(stack_text)
        by_proc[proc] += n
        by_act[(proc, act)] += n
        total += n
    summary = {"seed": args.seed, "algorithm": args.algorithm, "duration_s": args.duration,
               "rate_hz": args.rate, "samples": total,
               "process_share": {p: n / total for p, n in by_proc.items()} if total else {},
               "activity_share": {f"{p}: {a}": n / total for (p, a), n in by_act.most_common()} if total else {}}
    try:
        summary["planner_summary"] = {k: v for k, v in json.loads(
            (run_dir / "planner_summary.json").read_text()).items() if not isinstance(v, list)}
    except (OSError, ValueError):
        pass
    out.write_text(json.dumps(summary, indent=1))
    print(f"{total} running samples ({args.rate} Hz for {args.duration} s) of the planner and its worker:")
    for key, share in summary["activity_share"].items():
        print(f"  {100 * share:5.1f} %  {key}")
    ps = summary.get("planner_summary", {})
    if ps:
        print(f"decisions {ps.get('decisions')}, p50 {1e3 * (ps.get('decision_time_p50_s') or 0):.1f} ms, "
              f"p99 {1e3 * (ps.get('decision_time_p99_s') or 0):.1f} ms")
    print(f"wrote {out} and {raw}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
