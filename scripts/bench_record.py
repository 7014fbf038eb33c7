#!/usr/bin/env python3
"""Measure the limit of hrc_eval's `record` node: messages/s and MB/s it records without loss.

A publisher process sends messages of a given size on one topic at rising target rates, a
`record` process records them; after each level the bag's counts and the recorder's
publisher-sequence gaps give the loss. Prints a table and writes JSON. Run on demand, from the
repository root after scripts/setup.sh:

    scripts/bench_record.py [--rates 500,1000,2000,4000,8000] [--sizes 200,65536] [--seconds 3]
                            [--repeats 3] [--out runs/bench_record.json]

Uses its own ROS domain (HRC_BENCH_DOMAIN, default 104) with localhost discovery.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "install" / "hrc_eval" / "lib" / "hrc_eval" / "record"

PUBLISHER = textwrap.dedent("""
    import sys, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    from std_msgs.msg import UInt8MultiArray
    rate, size, seconds = float(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    rclpy.init()
    n = rclpy.create_node('bench_pub')
    pub = n.create_publisher(UInt8MultiArray, '/bench', QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE))
    t0 = time.monotonic()
    while pub.get_subscription_count() < 1 and time.monotonic() - t0 < 20:
        time.sleep(0.01)
    time.sleep(0.5)
    msg = UInt8MultiArray()
    msg.data = bytes(size)
    raw = __import__('rclpy.serialization', fromlist=['x']).serialize_message(msg)
    count, t0 = 0, time.monotonic()
    period = 1.0 / rate
    while True:
        now = time.monotonic()
        if now - t0 >= seconds:
            break
        due = t0 + count * period
        if due > now:
            time.sleep(min(due - now, 0.001))
            continue
        pub.publish(raw)
        count += 1
    elapsed = time.monotonic() - t0
    pub.wait_for_all_acked(rclpy.duration.Duration(seconds=2.0))
    print(count, elapsed, flush=True)
""")


def cpu_seconds(pid: int) -> float:
    try:
        f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError):
        return float("nan")


def one_level(rate: float, size: int, seconds: float, env: dict, tmp: Path) -> dict:
    bag = tmp / f"bag_{int(rate)}_{size}_{time.monotonic_ns()}"
    rec = subprocess.Popen([str(RECORD), "--ros-args", "-p", f"output:={bag}", "-p", "topics:=/bench",
                            "-p", "discovery_period_s:=0.2", "-p", "status_period_s:=0.0"],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, str(rate), str(size), str(seconds)],
                               env=env, stdout=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 30
        while "/bench" not in (bag / "metadata.yaml").read_text() if (bag / "metadata.yaml").exists() \
                else True:
            if time.monotonic() > deadline:
                break
            time.sleep(0.05)
        cpu0 = cpu_seconds(rec.pid)      # subscribed; the publisher starts 0.5 s later
        out, _ = pub.communicate(timeout=seconds + 60)
        sent, elapsed = out.split()[:2]
        time.sleep(0.3)
        cpu = cpu_seconds(rec.pid) - cpu0
    finally:
        os.killpg(rec.pid, signal.SIGINT)
        try:
            rec.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(rec.pid, signal.SIGKILL)
            rec.wait()
    stats = json.loads((bag / "record_stats.json").read_text())
    t = stats["topics"].get("/bench", {"messages": 0, "lost": 0})
    sent, elapsed = int(sent), float(elapsed)
    mcap_bytes = sum(p.stat().st_size for p in bag.glob("*.mcap"))
    return {"target_rate": rate, "size": size, "sent": sent, "sent_rate": sent / elapsed,
            "recorded": t["messages"], "lost_gaps": t["lost"], "missing": sent - t["messages"],
            "MB_per_s": sent * size / elapsed / 1e6, "recorder_cpu_s": cpu,
            "mcap_MB": mcap_bytes / 1e6}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rates", default="500,1000,2000,4000,8000")
    ap.add_argument("--sizes", default="200,65536", help="payload bytes per message")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "runs" / "bench_record.json"))
    args = ap.parse_args(argv)
    if not RECORD.exists():
        print(f"bench_record: {RECORD} missing: run scripts/setup.sh", file=sys.stderr)
        return 2
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("HRC_BENCH_DOMAIN", "104"),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for size in [int(s) for s in args.sizes.split(",")]:
            for rate in [float(r) for r in args.rates.split(",")]:
                reps = [one_level(rate, size, args.seconds, env, Path(tmp)) for _ in range(args.repeats)]
                row = {k: statistics.median(r[k] for r in reps) for k in reps[0]}
                row["runs"] = reps
                rows.append(row)
                print(f"size {size:>6} B  target {rate:>7.0f}/s  sent {row['sent_rate']:>8.0f}/s "
                      f"({row['MB_per_s']:6.2f} MB/s)  missing {row['missing']:>6.0f}  "
                      f"gaps {row['lost_gaps']:>6.0f}  recorder cpu {row['recorder_cpu_s']:.2f} s",
                      flush=True)
    print("\n| payload [B] | target [msg/s] | sent [msg/s] (median) | MB/s | missing (median of "
          f"{args.repeats}) | recorder CPU [s] over {args.seconds:g} s |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['size']:.0f} | {r['target_rate']:.0f} | {r['sent_rate']:.0f} | {r['MB_per_s']:.2f} | "
              f"{r['missing']:.0f} | {r['recorder_cpu_s']:.2f} |")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"seconds": args.seconds, "repeats": args.repeats,
                                          "rows": rows}, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
