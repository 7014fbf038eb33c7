#!/usr/bin/env python3
"""scripts/fit_monitor_leaf.py: the world's speed scale against the tool-hand distance, the
line DESPOT's leaf value times the arm's legs with (model_safety_leaf). (table + JSON)

Runs `--episodes` headless greedy episodes (the shipped world, its safety layer on) and, at
every world step in which the arm moves, records the distance from the tool point to the
nearest hand's centre and the scale the speed and separation monitor heads for. It prints
the scale's p10 / p50 / p90 per 0.1 m of distance and fits scale = (d - offset) / slope to
the medians between the stop and full speed (least squares), the values of ModelParams'
ssm_leaf_offset and ssm_leaf_slope. Greedy, so that the fit does not depend on the planner it
serves.

Run with the workspace sourced: `source install/setup.bash; .venv/bin/python
scripts/fit_monitor_leaf.py --episodes 8 --seed 300`. A benchmark, not a test.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def collect(scenario: str, episodes: int, seed: int) -> np.ndarray:
    from hrc_eval.episode import EpisodeConfig, run_episode
    from hrc_eval.experiments import episode_seeds
    from hrc_sim import world as world_module

    rows: list[tuple[float, float]] = []
    step = world_module.World.step

    def recording_step(world):
        result = step(world)
        last = world.safety.last
        if not world.done and last is not None and world.moving and world.hands:
            tcp = world.tcp_position()
            d = min(float(np.linalg.norm(tcp - h)) for h in world.hands.values())
            rows.append((d, float(last.target)))
        return result

    world_module.World.step = recording_step
    try:
        for s in episode_seeds(seed, episodes):
            run_episode(EpisodeConfig(scenario=scenario, algorithm="greedy", seed=int(s)))
    finally:
        world_module.World.step = step
    return np.asarray(rows, dtype=float).reshape(-1, 2)


def fit(samples: np.ndarray, width: float = 0.1) -> dict:
    bins = []
    for lo in np.arange(0.0, 2.0, width):
        sel = (samples[:, 0] >= lo) & (samples[:, 0] < lo + width)
        if sel.sum() >= 20:
            p10, p50, p90 = np.percentile(samples[sel, 1], [10, 50, 90])
            bins.append({"from_m": round(lo, 3), "to_m": round(lo + width, 3), "n": int(sel.sum()),
                         "p10": p10, "p50": p50, "p90": p90})
    mid = np.array([(b["from_m"] + b["to_m"]) / 2 for b in bins])
    med = np.array([b["p50"] for b in bins])
    use = (med > 0.05) & (med < 0.95)
    if use.sum() < 2:
        raise SystemExit("fit_monitor_leaf: too few distance bins between stop and full speed")
    k, c = np.polyfit(mid[use], med[use], 1)          # scale = k d + c
    return {"bins": bins, "slope_m": 1.0 / k, "offset_m": -c / k, "samples": int(len(samples))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--seed", type=int, default=300, help="root seed (a development seed)")
    ap.add_argument("--out", type=Path, default=None, help="write the table as JSON here")
    a = ap.parse_args(argv)
    res = fit(collect(a.scenario, a.episodes, a.seed))
    print("| tool-hand distance [m] | steps | scale p10 | p50 | p90 |\n|---|---|---|---|---|")
    for b in res["bins"]:
        print(f"| {b['from_m']:.1f}-{b['to_m']:.1f} | {b['n']} | {b['p10']:.2f} | {b['p50']:.2f} "
              f"| {b['p90']:.2f} |")
    print(f"\nscale = (d - {res['offset_m']:.3f}) / {res['slope_m']:.3f}  "
          f"({res['samples']} moving steps, {a.episodes} greedy episodes, seed {a.seed})")
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps({**res, "scenario": a.scenario, "episodes": a.episodes,
                                     "seed": a.seed}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
