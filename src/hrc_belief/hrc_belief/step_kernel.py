"""One hand step as evidence for every hypothesis of the goal tracker, compiled (numba).

As numpy expressions over (goals, hypotheses) the step costs some thirty small array
operations, and their call overhead, not the arithmetic, set the update time (line_profiler:
about 7x the single-beta tracker's). A loop over goals and hypotheses does the same
arithmetic without temporaries, and the transcendental functions left in it are the cost:
the loops below use one exp per goal and hypothesis (two where goals may switch) and one per
goal, bow angle and bow hypothesis, skipping those that cannot matter. GoalInference owns
the state and the meaning of every array (see its `_evidence`); these functions only update
them in place. Compiled on first use and cached next to this file (NUMBA_CACHE_DIR moves the
cache).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

LOG_HALF = -math.log(2.0)
# exp(-x) below this share of the outlier density is dropped (exact to ~1e-20 relative)
_SKIP = 46.0
# a bowed-reach likelihood is kept above this, so that no (goal, angle) is ruled out for good
_FLOOR = 1e-280


@njit(cache=True, nogil=True)
def bow_step(acc, cond, e, motion, col0, betas, outliers, thetas, goals, q, pt, d_used, d0,
             prior_p, learn_motion):
    """Bowed-reach hypotheses: a reach leaves at an angle theta_0 (a grid, unknown, uniform)
    to the way to its goal, turned about the vertical, and the angle shrinks in proportion to
    the distance still to go, theta = theta_0 d / d_0 (a reach that bows to one side and
    straightens out onto the goal). A step of length L from q to pt is von Mises-Fisher around that
    turned way with concentration beta L, except that with probability outliers[b] it goes
    anywhere (uniform): a step back or aside then costs every goal alike.

    acc[b, g, k] is the likelihood of the reach's steps under goal g and angle thetas[k], scaled
    so that sum over g, k of prior_p[g] acc[b, g, k] is 1. Column col0 + b of cond and e gets
    log P(goal | b) and P(goal | b), and motion the step's log predictive density (relative to
    1 / (2 pi), as the MaxEnt columns').
    """
    n_b, n_g, n_k = acc.shape
    sx, sy, sz = pt[0] - q[0], pt[1] - q[1], pt[2] - q[2]
    L = math.sqrt(sx * sx + sy * sy + sz * sz)
    if n_g == 0:
        return
    if L <= 1e-12:
        L, sx, sy, sz = 0.0, 1.0, 0.0, 0.0  # no evidence (kappa 0 below); any direction does
        ux, uy, uz = 1.0, 0.0, 0.0
    else:
        ux, uy, uz = sx / L, sy / L, sz / L
    # 1 - cosine of the step with each goal's turned way: the same for every bow hypothesis.
    # The angles are evenly spaced, so their cosines and sines follow by rotation.
    gap = np.empty((n_g, n_k))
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
            gap[g, k] = 1.0 - (c * along + s * across + vert)
            c, s = c * cd - s * sd, s * cd + c * sd
    for b in range(n_b):
        kappa = betas[b] * L
        # the in-model density (1 - o) C(kappa) exp(kappa cos) = a_in exp(-kappa (1 - cos))
        a_in = (1.0 - outliers[b]) * (kappa / (-math.expm1(-2.0 * kappa)) if kappa > 1e-12
                                      else 0.5)
        a_out = outliers[b] * 0.5
        skip = _SKIP + math.log(max(a_in / max(a_out, 1e-300), 1.0))
        total = 0.0
        for g in range(n_g):
            row = 0.0
            for k in range(n_k):
                x = kappa * gap[g, k]
                lik = a_out if x > skip else a_in * math.exp(-x) + a_out
                v = acc[b, g, k] * lik
                acc[b, g, k] = v
                row += v
            cond[g, col0 + b] = row          # the row sum for now
            total += prior_p[g] * row
        if not total > 0.0:            # every (goal, angle) ruled out: start them afresh
            for g in range(n_g):
                for k in range(n_k):
                    acc[b, g, k] = 1.0 / n_k
            total = 1.0
        for g in range(n_g):
            row = 0.0
            for k in range(n_k):
                v = max(acc[b, g, k] / total, _FLOOR)
                acc[b, g, k] = v
                row += v
            p = prior_p[g] * row
            e[g, col0 + b] = p
            cond[g, col0 + b] = math.log(p) if p > 0.0 else -np.inf
        if learn_motion:
            motion[col0 + b] += math.log(total)


@njit(cache=True, nogil=True)
def evidence_step(cond, e_prev, e, mix, probs, d, excess, d_used, d0, goals, pt, q, p_window,
                  betas, switch_from, eps, prior_p, log_prior, dir_scales, log_w, motion, lams,
                  W, v, learn_motion):
    """Update cond (log P(goal | h)) and e (its exp) from e_prev (e at the last step), motion
    (the reach's motion log-likelihood per h), W (h's weight in each lam-mixture, when
    learn_motion), mix (P(goal | lam)) and probs (P(goal)) for a hand that moved from q to pt
    (p_window: where it was direction_window_s ago); d gets the distances from pt to the
    goals, excess d - d0.

    Columns: MaxEnt IOC hypotheses 0..n-1 (betas; those from switch_from on switch goals with
    probability eps[h - switch_from] per step), then direction hypotheses (dir_scales), then
    the bowed-reach ones, which bow_step has already updated (their columns of cond and e,
    and motion).
    """
    n_g, n_h = cond.shape
    n = betas.size
    n_dir = n + dir_scales.size
    for g in range(n_g):
        dx = goals[g, 0] - pt[0]
        dy = goals[g, 1] - pt[1]
        dz = goals[g, 2] - pt[2]
        d[g] = math.sqrt(dx * dx + dy * dy + dz * dz)
        excess[g] = d[g] - d0[g]
    step_len = math.sqrt((pt[0] - q[0]) ** 2 + (pt[1] - q[1]) ** 2 + (pt[2] - q[2]) ** 2)
    velocity = pt - p_window
    vn = math.sqrt(velocity[0] ** 2 + velocity[1] ** 2 + velocity[2] ** 2)
    for h in range(n_dir):
        if h < n:
            beta = betas[h]
            if h >= switch_from:
                keep = 1.0 - eps[h - switch_from]
                for g in range(n_g):
                    x = e_prev[g, h] * keep + prior_p[g] * eps[h - switch_from]
                    cond[g, h] = (math.log(x) if x > 0.0 else -np.inf) \
                        - (d[g] - d_used[g]) * beta
            else:
                for g in range(n_g):
                    cond[g, h] -= (d[g] - d_used[g]) * beta
        else:
            k = dir_scales[h - n]
            for g in range(n_g):
                c = 0.0
                if vn > 1e-9:
                    c = ((goals[g, 0] - pt[0]) * velocity[0] + (goals[g, 1] - pt[1]) * velocity[1]
                         + (goals[g, 2] - pt[2]) * velocity[2]) / (vn * max(d[g], 1e-9))
                cond[g, h] = log_prior[g] + k * c
        m = -np.inf
        for g in range(n_g):
            m = max(m, cond[g, h])
        total = 0.0
        for g in range(n_g):
            x = math.exp(cond[g, h] - m)
            e[g, h] = x
            total += x
        lse = m + math.log(total)
        inv = 1.0 / total
        for g in range(n_g):
            cond[g, h] -= lse
            e[g, h] *= inv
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
