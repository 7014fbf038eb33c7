#!/usr/bin/env python3
"""Cost of the world's safety layer per step: `scripts/bench_safety.py [--steps N]`.

The arm streams planner-like commands (every 0.1 s, 0.3 s of pan motion) while a hand
wobbles near it; world.step is timed with the speed and separation monitor on and off.
Then the evasive retreat: the arm stands at its grasp of can_1 and a hand reaches for that
point at 0.5 m/s from the front, --repeats times; the world's retreat step (World._evade) is
timed in thread CPU time, so a loaded machine's preemption does not count.
Prints one JSON line (microseconds per step, best of --repeats; the retreat's median and
90th percentile over its steps) and writes it to --out if given.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for _pkg in ("hrc_common", "hrc_prm", "hrc_sim"):   # the pure-Python cores, from the source tree
    sys.path.insert(0, str(ROOT / "src" / _pkg))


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


def run_retreat(repeats: int) -> dict:
    from hrc_prm.robot import RobotModel
    from hrc_prm.scenario import load_scenario
    from hrc_sim.world import World, WorldParams

    sc = load_scenario("default")
    robot = RobotModel.for_scenario(sc)
    grasp = np.asarray(robot.ik_grasp(next(c for c in sc.cans if c.id == "can_1"),
                                      scenario=sc), float)
    tcp = np.asarray(robot.fk_ee(grasp), float)
    start = tcp + np.array([0.6, 0.0, 0.0])
    times: list[float] = []
    with World(sc, params=WorldParams(command_timeout_s=0)) as w:
        evade = w._evade

        def timed(*args):
            t = time.thread_time()
            r = evade(*args)
            if r:
                times.append(time.thread_time() - t)
            return r
        w._evade = timed
        for _ in range(repeats):
            w.set_state(grasp)
            for k in range(150):
                s = min(w.dt * k * 0.5 / 0.6, 1.0)
                w.set_hand("human", start + s * (tcp - start))
                w.step()
            contacts = w.counts["contact"]
    us = 1e6 * np.asarray(times)
    return {"retreat_step_cpu_us_median": round(float(np.median(us)), 1) if us.size else None,
            "retreat_step_cpu_us_p90": round(float(np.percentile(us, 90)), 1) if us.size else None,
            "retreat_steps": int(us.size), "retreat_contacts": contacts}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/bench_safety.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=None, help="write the JSON line to this file too")
    a = ap.parse_args(argv)
    on = min(run(True, a.steps)[0] for _ in range(a.repeats))
    off = min(run(False, a.steps)[0] for _ in range(a.repeats))
    doc = {"step_us_safety_on": round(on, 1), "step_us_safety_off": round(off, 1),
           "safety_layer_us": round(on - off, 1), "steps": a.steps}
    doc.update(run_retreat(a.repeats))
    line = json.dumps(doc)
    print(line)
    if a.out:
        with open(a.out, "w") as f:
            f.write(line + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
