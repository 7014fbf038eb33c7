"""One hand step as evidence for every hypothesis of the goal tracker, compiled (numba).

As numpy expressions over (goals, hypotheses) the step costs some thirty small array
operations, and their call overhead, not the arithmetic, set the update time (line_profiler:
about 7x the single-beta tracker's). A loop over goals and hypotheses does the same
arithmetic without temporaries. GoalInference owns the state and the meaning of every array
(see its `_evidence`); this function only updates them in place. Compiled on first use and
cached next to this file (NUMBA_CACHE_DIR moves the cache).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

LOG_HALF = -math.log(2.0)


@njit(cache=True, nogil=True)
def evidence_step(cond, e, mix, probs, d, d_used, goals, pt, step_len, velocity, betas,
                  switch_from, eps, prior_p, log_prior, dir_scales, log_w, motion, lams, W, v,
                  learn_motion):
    """Update cond (log P(goal | h)), e (its exp), motion (the reach's motion log-likelihood
    per h), W (h's weight in each lam-mixture, when learn_motion), mix (P(goal | lam)) and
    probs (P(goal)) for a hand now at pt; d gets the distances from pt to the goals.

    Columns: MaxEnt IOC hypotheses 0..n-1 (betas; those from switch_from on switch goals with
    probability eps[h - switch_from] per step), then direction hypotheses (dir_scales).
    """
    n_g, n_h = cond.shape
    n = betas.size
    for g in range(n_g):
        dx = goals[g, 0] - pt[0]
        dy = goals[g, 1] - pt[1]
        dz = goals[g, 2] - pt[2]
        d[g] = math.sqrt(dx * dx + dy * dy + dz * dz)
    vn = math.sqrt(velocity[0] ** 2 + velocity[1] ** 2 + velocity[2] ** 2)
    for h in range(n_h):
        if h < n:
            beta = betas[h]
            if h >= switch_from:
                keep = 1.0 - eps[h - switch_from]
                for g in range(n_g):
                    cond[g, h] = math.log(math.exp(cond[g, h]) * keep
                                          + prior_p[g] * eps[h - switch_from])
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
            total += math.exp(cond[g, h] - m)
        lse = m + math.log(total)
        for g in range(n_g):
            cond[g, h] -= lse
            e[g, h] = math.exp(cond[g, h])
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
