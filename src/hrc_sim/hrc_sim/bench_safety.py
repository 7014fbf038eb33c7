"""Cost of the world's safety layer per step: `python -m hrc_sim.bench_safety [--steps N]`.

The arm streams planner-like commands (every 0.1 s, 0.3 s of pan motion) while a hand
wobbles near it; world.step is timed with the speed and separation monitor on and off.
Prints one JSON line (microseconds per step, best of --repeats).
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np


def run(enabled: bool, steps: int) -> tuple[float, dict]:
    from hrc_prm.robot import JOINT_NAMES
    from hrc_prm.scenario import load_scenario
    from hrc_sim.safety import SafetyParams
    from hrc_sim.world import World, WorldParams

    with World(load_scenario("default"), params=WorldParams(
            safety=SafetyParams(enabled=enabled))) as w:
        hand = np.array([0.9, 0.1, 0.95])
        total = 0.0
        for k in range(steps):
            if k % 10 == 0:
                g = w.joint_positions
                g[0] = 1.5 * math.sin(0.002 * k)
                w.command_trajectory(list(JOINT_NAMES), [(list(g), 0.3)])
            w.set_hand("human", hand + [0.05 * math.sin(0.01 * k), 0.0, 0.0])
            t = time.perf_counter()
            w.step()
            total += time.perf_counter() - t
        return 1e6 * total / steps, dict(w.counts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_safety", description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    on = min(run(True, a.steps)[0] for _ in range(a.repeats))
    off = min(run(False, a.steps)[0] for _ in range(a.repeats))
    print(json.dumps({"step_us_safety_on": round(on, 1), "step_us_safety_off": round(off, 1),
                      "safety_layer_us": round(on - off, 1), "steps": a.steps}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
