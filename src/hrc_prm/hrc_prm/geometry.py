"""Batched distance primitives (numpy, vectorized over any leading axes).

Segments stand for capsules (distance minus radius), boxes are axis-aligned. Everything
broadcasts, so one call measures every link of every configuration against every obstacle.
"""

from __future__ import annotations

import numpy as np

__all__ = ["segment_point_distance", "segment_segment_distance", "segment_box_distance",
           "point_box_distance"]

_EPS = 1e-12


def segment_point_distance(a, b, p):
    """Distance from segments [a, b] (..., 3) to points p (..., 3)."""
    d = b - a
    dd = np.einsum("...k,...k->...", d, d)
    t = np.einsum("...k,...k->...", p - a, d) / np.maximum(dd, _EPS)
    t = np.clip(t, 0.0, 1.0)
    c = a + t[..., None] * d
    return np.linalg.norm(p - c, axis=-1)


def segment_segment_distance(p1, q1, p2, q2):
    """Distance between segments [p1, q1] and [p2, q2] (..., 3) (closest-point method with
    clamping, degenerate segments handled)."""
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = np.einsum("...k,...k->...", d1, d1)
    e = np.einsum("...k,...k->...", d2, d2)
    f = np.einsum("...k,...k->...", d2, r)
    c = np.einsum("...k,...k->...", d1, r)
    b = np.einsum("...k,...k->...", d1, d2)
    denom = a * e - b * b
    # s on segment 1 for the infinite lines (parallel -> 0), then clamp
    s = np.where(denom > _EPS, (b * f - c * e) / np.where(denom > _EPS, denom, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    e_safe = np.maximum(e, _EPS)
    a_safe = np.maximum(a, _EPS)
    t = (b * s + f) / e_safe
    # t outside [0, 1]: clamp t and recompute s
    t_lo = t < 0.0
    t_hi = t > 1.0
    s = np.where(t_lo, np.clip(-c / a_safe, 0.0, 1.0), s)
    s = np.where(t_hi, np.clip((b - c) / a_safe, 0.0, 1.0), s)
    t = np.clip(t, 0.0, 1.0)
    # degenerate segments (points)
    s = np.where(a <= _EPS, 0.0, s)
    t = np.where(e <= _EPS, np.clip(np.where(a <= _EPS, 0.0, t), 0.0, 1.0), t)
    c1 = p1 + s[..., None] * d1
    c2 = p2 + t[..., None] * d2
    return np.linalg.norm(c1 - c2, axis=-1)


def point_box_distance(p, lo, hi):
    """Distance from points to axis-aligned boxes [lo, hi] (0 inside)."""
    return np.linalg.norm(p - np.clip(p, lo, hi), axis=-1)


def segment_box_distance(a, b, lo, hi):
    """Exact distance from segments [a, b] to axis-aligned boxes [lo, hi] (0 if they meet).

    The squared distance along the segment is convex and piecewise quadratic, with pieces
    split where a coordinate crosses a face plane (at most 6 breakpoints). On each of the 7
    pieces the active faces are fixed, so its minimiser has a closed form; the smallest of the
    7 clipped minimisers is the answer.
    """
    a, b, lo, hi = np.broadcast_arrays(a, b, lo, hi)
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(np.abs(d) > _EPS, 1.0 / np.where(np.abs(d) > _EPS, d, 1.0), 0.0)
        t_lo = np.where(np.abs(d) > _EPS, (lo - a) * inv, 0.0)
        t_hi = np.where(np.abs(d) > _EPS, (hi - a) * inv, 0.0)
    shape = a.shape[:-1]
    ts = np.concatenate([np.zeros(shape + (1,)), np.ones(shape + (1,)),
                         np.clip(t_lo, 0.0, 1.0), np.clip(t_hi, 0.0, 1.0)], axis=-1)
    ts.sort(axis=-1)                               # (..., 8)
    ta, tb = ts[..., :-1], ts[..., 1:]             # (..., 7) pieces
    tm = 0.5 * (ta + tb)
    a_ = a[..., None, :]
    d_ = d[..., None, :]
    lo_ = lo[..., None, :]
    hi_ = hi[..., None, :]
    pm = a_ + tm[..., None] * d_                   # (..., 7, 3)
    below = pm < lo_
    above = pm > hi_
    face = np.where(below, lo_, hi_)
    active = below | above
    dk = np.where(active, d_, 0.0)
    num = np.einsum("...k,...k->...", dk, face - a_)
    den = np.einsum("...k,...k->...", dk, dk)
    tstar = np.where(den > _EPS, num / np.where(den > _EPS, den, 1.0), tm)
    tstar = np.clip(tstar, ta, tb)
    p = a_ + tstar[..., None] * d_
    dist = np.linalg.norm(p - np.clip(p, lo_, hi_), axis=-1)
    return dist.min(axis=-1)


def segment_box_lower_bound(a, b, lo, hi):
    """Cheap lower bound on segment-box distance: the larger of the separations along the
    coordinate axes (exact when the closest box feature is a face the segment projects on)."""
    smin = np.minimum(a, b)
    smax = np.maximum(a, b)
    sep = np.maximum(np.maximum(lo - smax, smin - hi), 0.0)
    return sep.max(axis=-1)


def segment_box_upper_bound(a, b, lo, hi):
    """Cheap upper bound on segment-box distance: the nearest of end points and midpoint."""
    m = 0.5 * (a + b)
    return np.minimum(np.minimum(point_box_distance(a, lo, hi), point_box_distance(b, lo, hi)),
                      point_box_distance(m, lo, hi))


def min_segment_box_distance(a, b, r, lo, hi, exact_below=np.inf):
    """min over capsules (a, b, r: (N, L, 3), (N, L, 3), (L,)) and boxes (lo, hi: (B, 3)) of
    capsule-box clearance, (N,).

    Exact where the result is below ``exact_below`` (default: everywhere); above it, a lower
    bound that is still >= ``exact_below``. Bounds prune the pairs first so the exact kernel
    runs only on pairs that can hold the minimum.
    """
    A = a[:, :, None, :]
    Bp = b[:, :, None, :]
    lo_ = lo[None, None]
    hi_ = hi[None, None]
    rr = r[None, :, None]
    lb = segment_box_lower_bound(A, Bp, lo_, hi_) - rr          # (N, L, B)
    ub = segment_box_upper_bound(A, Bp, lo_, hi_) - rr
    n = a.shape[0]
    lb = lb.reshape(n, -1)
    ub = ub.reshape(n, -1)
    U = np.minimum(ub.min(axis=1), exact_below)                 # (N,)
    cand = lb <= U[:, None]
    out = np.where(cand, np.inf, lb)
    ii, pp = np.nonzero(cand)
    if ii.size:
        nl, nb = a.shape[1], lo.shape[0]
        li, bi = pp // nb, pp % nb
        d = segment_box_distance(a[ii, li], b[ii, li], lo[bi], hi[bi]) - r[li]
        out[ii, pp] = d
    return out.min(axis=1)
