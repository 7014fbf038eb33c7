"""``build_roadmap``: build (or load) the cached roadmap for a scenario and print one JSON line.

Exit codes: 0 done, 1 the roadmap cannot be built (unreachable can, disconnected goal),
2 bad arguments or scenario file. Logs and progress bars go to stderr, the JSON to stdout.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="build_roadmap",
        description="Build the UR5e joint-space PRM for a scenario and cache it (.npz). "
                    "Prints one JSON line: nodes, edges, components, goals_reachable, "
                    "build_seconds, cache_path, hash, cached.")
    p.add_argument("--scenario", default="default",
                   help="shipped scenario name (default, cans12, cans24, two_humans) or a "
                        "YAML path (default: %(default)s)")
    p.add_argument("--n-prm", type=int, default=1000, help="roadmap nodes (default: %(default)s)")
    p.add_argument("--k", type=int, default=10, help="nearest neighbours per node "
                                                     "(default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="sampling seed (default: %(default)s)")
    p.add_argument("--cache-dir", default=None,
                   help="cache directory (default: $HRC_CACHE_DIR or ~/.cache/hrc)")
    p.add_argument("--force", action="store_true", help="rebuild even if a valid cache exists")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--quiet", action="store_true", help="no log lines (JSON only)")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from .cache import load_or_build
    from .robot import UnreachableError
    from .roadmap import RoadmapError
    from .scenario import ScenarioError, load_scenario

    def log(msg):
        if not args.quiet:
            print(f"[build_roadmap] {msg}", file=sys.stderr, flush=True)

    if args.n_prm < 2 or args.k < 1:
        print("build_roadmap: error: --n-prm must be >= 2 and --k >= 1", file=sys.stderr)
        return 2
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as e:
        print(f"build_roadmap: error: bad scenario: {e}", file=sys.stderr)
        return 2
    try:
        rm = load_or_build(scenario, n_prm=args.n_prm, k=args.k, seed=args.seed,
                           cache_dir=args.cache_dir, force=args.force, log=log,
                           progress=not args.no_progress and not args.quiet)
    except ValueError as e:
        code = 1 if isinstance(e, UnreachableError) else 2
        print(f"build_roadmap: error: {e}", file=sys.stderr)
        return code
    except (RoadmapError, OSError) as e:
        print(f"build_roadmap: error: {e}", file=sys.stderr)
        return 1
    m = rm.meta
    out = {
        "scenario": scenario.name,
        "nodes": rm.n_nodes,
        "edges": rm.n_edges,
        "components": m.get("components"),
        "goals": len(rm.goal_ids),
        "goals_reachable": int(np.isfinite(rm.dist[:, rm.start_node]).sum()),
        "build_seconds": m.get("build_seconds"),
        "cached": "rebuild_reason" not in m,
        "load_seconds": round(m["loaded_seconds"], 5) if "loaded_seconds" in m else None,
        "cache_path": m.get("cache_path"),
        "hash": m.get("hash"),
        "n_prm": args.n_prm, "k": args.k, "seed": args.seed,
    }
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
