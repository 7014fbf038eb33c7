"""One hand step as evidence for every hypothesis of the goal tracker, compiled (numba).

As numpy expressions over (goals, hypotheses) the step costs some thirty small array
operations, and their call overhead, not the arithmetic, set the update time (line_profiler:
about 7x the single-beta tracker's). A loop over goals and hypotheses does the same
arithmetic without temporaries, and the transcendental functions left in it are the cost:
one exp per goal and hypothesis, and per goal, bow angle and bow hypothesis, in loops that
vectorise (`_exp_into`: numba's math.exp does not; 13 us of a 60 us update at 24 goals).
GoalInference owns the state and the meaning of every array (see its `_evidence`); these
functions only update them in place. Compiled on first use and cached next to this file
(NUMBA_CACHE_DIR moves the cache).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

LOG_HALF = -math.log(2.0)
# a bowed-reach likelihood is kept above this, so that no (goal, angle) is ruled out for good
_FLOOR = 1e-280
# Reassociation and contraction let LLVM vectorise the loops; no "nnan"/"ninf": -inf is a
# value here (a goal ruled out by a hypothesis).
_FAST = {"reassoc", "contract", "arcp", "nsz"}
_LOG2E = 1.4426950408889634
_LN2_HI = 0.693145751953125
_LN2_LO = 1.42860682030941723212e-6


@njit(inline="always", fastmath=_FAST)
def _exp_into(x, n, bits):
    """x[:n] <- exp(x[:n]), arguments clamped to [-708, 709]. libm's exp is a call per element
    and does not vectorise; this is Cody-Waite range reduction, a degree-12 Taylor polynomial
    (|r| <= ln 2 / 2: relative error ~1e-15) and the power of two written into the exponent
    bits (bits: int64 scratch of at least n)."""
    for i in range(n):
        v = min(max(x[i], -708.0), 709.0)
        k = math.floor(v * _LOG2E + 0.5)
        r = (v - k * _LN2_HI) - k * _LN2_LO
        p = 2.08767569878681e-09
        p = p * r + 2.505210838544172e-08
        p = p * r + 2.755731922398589e-07
        p = p * r + 2.7557319223985893e-06
        p = p * r + 2.48015873015873e-05
        p = p * r + 0.0001984126984126984
        p = p * r + 0.001388888888888889
        p = p * r + 0.008333333333333333
        p = p * r + 0.041666666666666664
        p = p * r + 0.16666666666666666
        p = p * r + 0.5
        p = p * r + 1.0
        x[i] = p * r + 1.0
        bits[i] = (np.int64(k) + 1023) << 52
    two = bits.view(np.float64)
    for i in range(n):
        x[i] *= two[i]


@njit(cache=True, nogil=True, fastmath=_FAST)
def bow_step(acc, cond, e, motion, col0, betas, outliers, thetas, goals, q, pt, d_used, d0,
             prior_p, learn_motion):
    """Bowed-reach hypotheses: a reach leaves at an angle theta_0 (a grid, unknown) to the way
    to its goal, turned about the vertical, and the angle shrinks in proportion to the
    distance still to go, theta = theta_0 d / d_0 (a reach that bows to one side and
    straightens out onto the goal). A step of length L from q to pt is von Mises-Fisher around
    that turned way with concentration beta L, except that with probability outliers[b] it
    goes anywhere (uniform): a step back or aside then costs every goal alike.

    acc[b, g, k] is the likelihood of the reach's steps under goal g and angle thetas[k] (times
    the angle's prior), scaled so that sum over g, k of prior_p[g] acc[b, g, k] is 1. Column
    col0 + b of cond and e gets log P(goal | b) and P(goal | b), and motion the step's log
    predictive density (relative to 1 / (2 pi), as the MaxEnt columns').
    """
    n_b, n_g, n_k = acc.shape
    if n_g == 0:
        return
    sx, sy, sz = pt[0] - q[0], pt[1] - q[1], pt[2] - q[2]
    L = math.sqrt(sx * sx + sy * sy + sz * sz)
    if L <= 1e-12:
        L, ux, uy, uz = 0.0, 1.0, 0.0, 0.0     # no evidence (kappa 0 below); any direction
    else:
        ux, uy, uz = sx / L, sy / L, sz / L
    # 1 - cosine of the step with each goal's turned way, the same for every bow hypothesis.
    # The angles are evenly spaced, so their cosines and sines follow by rotation.
    n = n_g * n_k
    gap = np.empty(n)
    x = np.empty(n)
    bits = np.empty(n, dtype=np.int64)
    dth = (thetas[-1] - thetas[0]) / max(n_k - 1, 1)
    for g in range(n_g):
        dg = max(d_used[g], 1e-9)
        wx = (goals[g, 0] - q[0]) / dg
        wy = (goals[g, 1] - q[1]) / dg
        wz = (goals[g, 2] - q[2]) / dg
        along = wx * ux + wy * uy           # horizontal parts, for the turn about the vertical
        across = wx * uy - wy * ux
        vert = wz * uz
        left = min(dg / max(d0[g], 1e-9), 1.0)
        c, s = math.cos(thetas[0] * left), math.sin(thetas[0] * left)
        cd, sd = math.cos(dth * left), math.sin(dth * left)
        for k in range(n_k):
            gap[g * n_k + k] = 1.0 - (c * along + s * across + vert)
            c, s = c * cd - s * sd, s * cd + c * sd
    for b in range(n_b):
        kappa = betas[b] * L
        # the in-model density (1 - o) C(kappa) exp(kappa cos) = a_in exp(-kappa (1 - cos))
        a_in = (1.0 - outliers[b]) * (kappa / (-math.expm1(-2.0 * kappa)) if kappa > 1e-12
                                      else 0.5)
        a_out = outliers[b] * 0.5
        for i in range(n):
            x[i] = -kappa * gap[i]
        _exp_into(x, n, bits)
        total = 0.0
        for g in range(n_g):
            row = 0.0
            for k in range(n_k):
                v = acc[b, g, k] * (a_in * x[g * n_k + k] + a_out)
                acc[b, g, k] = v
                row += v
            total += prior_p[g] * row
        if not total > 0.0:            # every (goal, angle) ruled out: start them afresh
            for g in range(n_g):
                for k in range(n_k):
                    acc[b, g, k] = 1.0 / n_k
            total = 1.0
        inv = 1.0 / total
        for g in range(n_g):
            row = 0.0
            for k in range(n_k):
                v = max(acc[b, g, k] * inv, _FLOOR)
                acc[b, g, k] = v
                row += v
            p = prior_p[g] * row
            e[g, col0 + b] = p
            cond[g, col0 + b] = math.log(p)
        if learn_motion:
            motion[col0 + b] += math.log(total)


@njit(cache=True, nogil=True, fastmath=_FAST)
def evidence_step(cond, e_prev, e, mix, probs, d, excess, d_used, d0, goals, pt, q, p_window,
                  betas, switch_from, eps, prior_p, log_prior, dir_scales, log_w, motion, lams,
                  W, v, learn_motion):
    """Update e (P(goal | h)) from e_prev (e at the last step), cond (log P(goal | h)) of the
    columns without goal switches (those with switches are left for the caller to take from
    e when it needs them), motion (the reach's motion log-likelihood per h), W (h's weight in
    each lam-mixture, when learn_motion), mix (P(goal | lam)) and probs (P(goal)) for a hand
    that moved from q to pt (p_window: where it was direction_window_s ago); d gets the
    distances from pt to the goals, excess d - d0.

    Columns: MaxEnt IOC hypotheses 0..n-1 (betas; those from switch_from on switch goals with
    probability eps[h - switch_from] per step), then direction hypotheses (dir_scales), then
    the bowed-reach ones, which bow_step has already updated (their columns of cond and e,
    and motion).
    """
    n_g, n_h = cond.shape
    n = betas.size
    n_dir = n + dir_scales.size
    z = np.empty(n_g)
    bits = np.empty(n_g, dtype=np.int64)
    for g in range(n_g):
        dx = goals[g, 0] - pt[0]
        dy = goals[g, 1] - pt[1]
        dz = goals[g, 2] - pt[2]
        d[g] = math.sqrt(dx * dx + dy * dy + dz * dz)
        excess[g] = d[g] - d0[g]
    step_len = math.sqrt((pt[0] - q[0]) ** 2 + (pt[1] - q[1]) ** 2 + (pt[2] - q[2]) ** 2)
    vx, vy, vz = pt[0] - p_window[0], pt[1] - p_window[1], pt[2] - p_window[2]
    vn = math.sqrt(vx * vx + vy * vy + vz * vz)
    for h in range(n_dir):
        switching = switch_from <= h < n
        if h < n:
            beta = betas[h]
            for g in range(n_g):
                z[g] = -(d[g] - d_used[g]) * beta
            if not switching:
                for g in range(n_g):
                    z[g] += cond[g, h]
        else:
            k = dir_scales[h - n]
            for g in range(n_g):
                c = 0.0
                if vn > 1e-9:
                    c = ((goals[g, 0] - pt[0]) * vx + (goals[g, 1] - pt[1]) * vy
                         + (goals[g, 2] - pt[2]) * vz) / (vn * max(d[g], 1e-9))
                z[g] = log_prior[g] + k * c
        m = -np.inf
        for g in range(n_g):
            m = max(m, z[g])
        if not switching:
            for g in range(n_g):
                cond[g, h] = z[g]
        for g in range(n_g):
            z[g] -= m
        _exp_into(z, n_g, bits)
        if switching:
            # the goal may have changed before the step: P(g) = e_prev keep + prior eps
            ep = eps[h - switch_from]
            keep = 1.0 - ep
            for g in range(n_g):
                z[g] *= e_prev[g, h] * keep + prior_p[g] * ep
        total = 0.0
        for g in range(n_g):
            total += z[g]
        lse = m + math.log(total)        # log of the step's predictive (MaxEnt: its goal term)
        inv = 1.0 / total
        for g in range(n_g):
            e[g, h] = z[g] * inv
        if not switching:
            for g in range(n_g):
                cond[g, h] -= lse
        if learn_motion:
            if h < n:
                kappa = betas[h] * step_len
                motion[h] += math.log(kappa) - kappa - math.log(-math.expm1(-2.0 * kappa)) + lse
            else:
                motion[h] += LOG_HALF
    if learn_motion:
        for j in range(lams.size):
            top = -np.inf
            for h in range(n_h):
                top = max(top, log_w[h] + motion[h] * lams[j])
            s = 0.0
            for h in range(n_h):
                W[h, j] = math.exp(log_w[h] + motion[h] * lams[j] - top)
                s += W[h, j]
            for h in range(n_h):
                W[h, j] /= s
    total = 0.0
    for g in range(n_g):
        p = 0.0
        for j in range(lams.size):
            x = 0.0
            for h in range(n_h):
                x += e[g, h] * W[h, j]
            mix[g, j] = x
            p += x * v[j]
        probs[g] = p
        total += p
    for g in range(n_g):
        probs[g] /= total
