#!/usr/bin/env python3
"""Benchmark hrc_prm: roadmap build and cache load for several N_PRM, plus the per-call cost
of the planner's queries and of the kinematics/clearance kernels.

Prints a table and writes JSON (default bench/results/roadmap.json). Medians over repeats;
the machine is shared, so compare ratios within one run.

    .venv/bin/python scripts/bench_roadmap.py [--sizes 500 1000 2000 4000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "hrc_prm"))

import numpy as np  # noqa: E402

from hrc_prm.cache import load_roadmap, save_roadmap  # noqa: E402
from hrc_prm.collision import ClearanceModel  # noqa: E402
from hrc_prm.robot import RobotModel  # noqa: E402
from hrc_prm.roadmap import build_roadmap  # noqa: E402
from hrc_prm.scenario import load_scenario  # noqa: E402


def _per_call(fn, n: int, repeats: int = 5) -> float:
    """Median seconds per call of fn over `repeats` batches of n calls."""
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(n):
            fn()
        out.append((time.perf_counter() - t) / n)
    return statistics.median(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 1000, 2000, 4000])
    ap.add_argument("--k", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3, help="builds per size (median)")
    ap.add_argument("--loads", type=int, default=20, help="cache loads per size (median)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "roadmap.json"))
    args = ap.parse_args(argv)

    scen = load_scenario(args.scenario)
    robot = RobotModel.for_scenario(scen)
    build_roadmap(scen, robot, n_prm=60, k=5, seed=0)      # warm imports and caches
    rows = []
    keep = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            times, rm = [], None
            for r in range(args.repeats):
                t = time.perf_counter()
                rm = build_roadmap(scen, robot, n_prm=n, k=args.k, seed=args.seed)
                times.append(time.perf_counter() - t)
            path = save_roadmap(rm, Path(tmp) / f"rm_{n}.npz")
            loads = []
            for _ in range(args.loads):
                t = time.perf_counter()
                load_roadmap(path, expected_hash=rm.hash)
                loads.append(time.perf_counter() - t)
            m = rm.meta
            rows.append({
                "n_prm": n, "k": args.k, "nodes": rm.n_nodes, "edges": rm.n_edges,
                "components": m["components"], "edges_checked": m["edges_checked"],
                "configs_evaluated": m["configurations_evaluated"],
                "build_s_median": statistics.median(times), "build_s_all": times,
                "stage_s": m["timings"],
                "load_ms_median": 1e3 * statistics.median(loads),
                "load_ms_max": 1e3 * max(loads),
                "file_kb": os.path.getsize(path) / 1024,
            })
            keep[n] = rm

    # planner-side queries on the N = 1000 (or first) roadmap
    rm = keep.get(1000) or keep[args.sizes[0]]
    rng = np.random.default_rng(1)
    qs = rng.uniform(robot.joint_lower, robot.joint_upper, (1000, 6))
    nodes = rng.integers(0, rm.n_nodes, 1000)
    it = iter(range(10**9))
    q_of = lambda: qs[next(it) % 1000]            # noqa: E731
    i_of = lambda: int(nodes[next(it) % 1000])    # noqa: E731
    queries = {
        "nearest_us": 1e6 * _per_call(lambda: rm.nearest(q_of()), 2000),
        "nearest_batch1000_us_per_q": 1e6 * _per_call(lambda: rm.nearest(qs), 20) / 1000,
        "next_toward_us": 1e6 * _per_call(lambda: rm.next_toward(2, i_of()), 20000),
        "distance_to_us": 1e6 * _per_call(lambda: rm.distance_to(2, i_of()), 20000),
        "neighbors_us": 1e6 * _per_call(lambda: rm.neighbors(i_of()), 20000),
        "edge_path_us": 1e6 * _per_call(
            lambda: rm.edge_path(int(rm.start_node), int(rm.neighbors(rm.start_node)[0]),
                                 0.05), 2000),
        "dist_array_lookup_us": 1e6 * _per_call(lambda: rm.dist[2, i_of()], 20000),
    }
    # kernels, per configuration
    Q = rng.uniform(robot.joint_lower, robot.joint_upper, (20000, 6))
    cm = ClearanceModel(robot, scen)
    kernels = {
        "fk_ee_numpy_us_per_q": 1e6 * _per_call(lambda: robot.fk_ee(Q), 5) / len(Q),
        "fk_pinocchio_us_per_q": 1e6 * _per_call(lambda: robot.fk_pinocchio(Q[0]), 2000),
        "link_capsules_us_per_q": 1e6 * _per_call(lambda: robot.link_capsules(Q), 5) / len(Q),
        "roadmap_margins_us_per_q": 1e6 * _per_call(lambda: cm.margins(Q), 5) / len(Q),
        "distance_to_scene_exact_us_per_q": 1e6 * _per_call(
            lambda: robot.distance_to_scene(Q[:5000]), 3) / 5000,
        "distance_to_sphere_us_per_q": 1e6 * _per_call(
            lambda: robot.distance_to_sphere(Q, Q[:, :3] * 0 + [0.8, 0, 0.9], 0.05), 5)
        / len(Q),
        "ik_grasp_ms": 1e3 * _per_call(lambda: robot.ik_grasp(scen.cans[0]), 10, 3),
    }
    result = {
        "scenario": scen.name, "k": args.k, "seed": args.seed, "repeats": args.repeats,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                    "platform": platform.platform()},
        "builds": rows, "queries_on_n": rm.n_nodes, "queries": queries, "kernels": kernels,
    }

    print(f"hrc_prm roadmap benchmark: scenario {scen.name}, k = {args.k}, "
          f"median of {args.repeats} builds / {args.loads} loads")
    print(f"{'N_PRM':>6} {'nodes':>6} {'edges':>6} {'comp':>4} {'checked':>8} "
          f"{'configs':>8} {'build s':>8} {'edges s':>8} {'load ms':>8} {'KB':>6}")
    for r in rows:
        print(f"{r['n_prm']:>6} {r['nodes']:>6} {r['edges']:>6} {r['components']:>4} "
              f"{r['edges_checked']:>8} {r['configs_evaluated']:>8} "
              f"{r['build_s_median']:>8.2f} {r['stage_s']['edges_s']:>8.2f} "
              f"{r['load_ms_median']:>8.2f} {r['file_kb']:>6.0f}")
    print(f"queries on the {rm.n_nodes}-node roadmap (us per call):")
    for k, v in queries.items():
        print(f"  {k:<32} {v:9.2f}")
    print("kernels:")
    for k, v in kernels.items():
        print(f"  {k:<32} {v:9.2f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
