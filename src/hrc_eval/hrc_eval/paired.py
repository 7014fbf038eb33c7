"""Paired comparison of algorithms over the same seeded episodes.

Every algorithm of a run meets the same humans (same seeds), and single episodes are chaotic
(one changed decision changes which cans the human takes), so the difference per seed says
more than two means side by side: its mean, standard error, median, and how often one side
was faster.
"""
from __future__ import annotations

import numpy as np


def completion_times(results: list[dict], max_time_s: float | None = None) -> dict:
    """{algorithm: {seed: seconds}}; an unfinished episode counts its time limit."""
    out: dict = {}
    for r in results:
        cfg = r["config"]
        t = r["completion_time_s"] if r["done"] else (max_time_s or cfg.get("max_time_s"))
        out.setdefault(cfg["algorithm"], {})[cfg["seed"]] = float(t)
    return out


def paired_differences(results: list[dict], reference: str) -> dict:
    """Per algorithm other than `reference`: completion time minus the reference's, per seed."""
    times = completion_times(results)
    if reference not in times:
        return {}
    ref = times[reference]
    out = {}
    for alg, by_seed in times.items():
        if alg == reference:
            continue
        seeds = sorted(set(by_seed) & set(ref))
        if not seeds:
            continue
        d = np.array([by_seed[s] - ref[s] for s in seeds])
        out[alg] = {
            "reference": reference,
            "episodes": len(seeds),
            "mean_s": float(d.mean()),
            "stderr_s": float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else 0.0,
            "median_s": float(np.median(d)),
            "faster": int(np.sum(d < -1e-9)),
            "slower": int(np.sum(d > 1e-9)),
        }
    return out


def format_paired(paired: dict) -> str:
    lines = []
    for alg, p in paired.items():
        lines.append(f"{alg} - {p['reference']}, paired over {p['episodes']} episodes: "
                     f"{p['mean_s']:+.2f} +- {p['stderr_s']:.2f} s (median {p['median_s']:+.2f} s), "
                     f"faster in {p['faster']}, slower in {p['slower']}")
    return "\n".join(lines)
