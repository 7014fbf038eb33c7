"""`python -m hrc_planner.warm_up`: compile the planner's numba kernels into numba's cache.

scripts/setup.sh runs it after a build that changed them, so the first planner a fresh
checkout starts loads its kernels in a fraction of a second instead of compiling them for
many seconds. Builds (or loads) the default scenario's roadmap on the way.
"""
from __future__ import annotations

import argparse
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hrc_planner.warm_up", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="default")
    args = ap.parse_args(argv)
    from hrc_planner.config import PlannerConfig, build_stack
    t0 = time.perf_counter()
    stack = build_stack(PlannerConfig.shipped(scenario=args.scenario), warm_up=False)
    kernels = stack.model.warm_up()
    print(f"[warm_up] planner kernels ready in {kernels:.1f} s ({time.perf_counter() - t0:.1f} s "
          f"with the roadmap)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
