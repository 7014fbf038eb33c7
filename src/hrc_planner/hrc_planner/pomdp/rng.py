"""Many reproducible random variates from the one uniform number a DESPOT scenario gets per step.

DESPOT gives each scenario a single uniform number per depth. The HRC model needs several
(hand noise in x, y, z and a retarget choice per human), so the number seeds a SplitMix64
stream, evaluated for all scenarios at once in numpy's wrapping uint64 arithmetic.
"""
from __future__ import annotations

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_TO_UNIT = 1.0 / float(1 << 53)


def _mix(z: np.ndarray) -> np.ndarray:
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def uniforms(randoms: np.ndarray, count: int) -> np.ndarray:
    """(K, count) uniforms in [0, 1), a deterministic function of the (K,) inputs in [0, 1)."""
    seeds = (np.asarray(randoms, dtype=np.float64) * float(1 << 53)).astype(np.uint64)
    with np.errstate(over="ignore"):
        steps = (np.arange(1, count + 1, dtype=np.uint64) * _GOLDEN)[None, :]
        z = _mix(seeds[:, None] + steps)
    return (z >> np.uint64(11)).astype(np.float64) * _TO_UNIT


def normals(u: np.ndarray) -> np.ndarray:
    """Standard normals from pairs of uniforms (Box-Muller, cosine branch); u: (..., 2n) -> (..., n)."""
    u1 = np.maximum(u[..., 0::2], 1e-300)
    u2 = u[..., 1::2]
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
