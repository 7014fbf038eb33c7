"""Certified edge checking for the roadmap: per-capsule clearance margins and how fast they
can change along a joint-space segment.

Margins. For a configuration q, one margin per scene-checked capsule (clearance to the table
and cans minus D_obs) and one per self-collision pair (clearance minus SELF_MARGIN). They are
lower bounds, exact below ``refine_below`` (cheap axis-separation bounds prune the rest), so a
margin >= 0 proves the configuration valid.

Rates. Along q(t) = q_a + t (q_b - q_a), a point of capsule l moves at most
L_l = sum_j |dq_j| R_jl per unit t, where R_jl bounds the distance from joint j's axis to
the capsule (exact for the joint right below it, plus the DH link offsets further down).
Distances to fixed sets are 1-Lipschitz, so a margin falls at most L_l per unit t. A self
pair only moves relative to itself through the joints between its two frames, so its rate
sums over those joints only. An interval [t_a, t_b] whose end margins satisfy m_a + m_b >= L (t_b - t_a)
for every row is collision-free everywhere on it, not only at sampled points.

Edges are checked together, level by level (bisection order, coarse to fine): each round
evaluates the midpoints of every interval not yet certified, drops edges whose midpoint
violates a margin, and stops an edge as invalid when an interval is still uncertified below
``min_step`` rad (margin ~0). Colliding edges usually fail in the first rounds.
"""

from __future__ import annotations

import numpy as np

from .geometry import segment_box_distance, segment_segment_distance
from .robot import (_DH_FIXED, CAPSULES, DH_A, DH_D, SELF_MARGIN, SELF_PAIRS, RobotModel,
                    scene_boxes)
from .scenario import Scenario

__all__ = ["ClearanceModel"]


def _axis_sep(smin, smax, lo, hi):
    return np.maximum(np.maximum(lo - smax, smin - hi), 0.0).max(axis=-1)


class ClearanceModel:
    """Margins and rates for one robot in one scenario (all cans present)."""

    def __init__(self, robot: RobotModel, scenario: Scenario, refine_below: float = 0.05):
        self.robot = robot
        self.d_obs = float(scenario.distances.d_obs)
        self.refine_below = float(refine_below)
        boxes = scene_boxes(scenario)
        self.table_lo, self.table_hi = boxes[0, 0], boxes[0, 1]
        self.can_lo, self.can_hi = boxes[1:, 0], boxes[1:, 1]
        self.union_lo = self.can_lo.min(axis=0)
        self.union_hi = self.can_hi.max(axis=0)
        self.scene_caps = np.array([i for i, c in enumerate(CAPSULES) if c.scene])
        self.pairs = np.array(SELF_PAIRS, dtype=int)
        self.radii = robot.capsule_radii
        self.n_rows = len(self.scene_caps) + len(self.pairs)
        # R[l, j]: bound on the distance of capsule l's points from joint j's axis (0 if
        # joint j does not move l). For the joint right below the capsule's frame it is exact
        # (the capsule is rigid in that joint's rotating frame); further down, the DH link
        # offsets in between are added (triangle inequality).
        link = np.hypot(DH_A, DH_D)
        R = np.zeros((len(CAPSULES), 6))
        axial = np.zeros(len(CAPSULES), bool)       # capsule on its own frame's z axis
        for li, c in enumerate(CAPSULES):
            p = np.array([c.p0, c.p1], float)
            axial[li] = np.allclose(p[:, :2], 0.0)
            if c.frame == 0:
                continue
            D = _DH_FIXED[c.frame - 1]
            pj = p @ D[:3, :3].T + D[:3, 3]          # in joint (frame-1)'s rotating frame
            R[li, c.frame - 1] = np.hypot(pj[:, 0], pj[:, 1]).max()
            reach = np.linalg.norm(pj, axis=1).max()
            for j in range(c.frame - 1):
                R[li, j] = link[j:c.frame - 1].sum() + reach
        self.R = R
        rs = R[self.scene_caps]
        # a pair's distance changes only with the joints between its two frames (the rest
        # moves both rigidly), and not with the joint whose axis the nearer capsule lies on
        rp = np.zeros((len(self.pairs), 6))
        for k, (i, j) in enumerate(self.pairs):
            near, far = (i, j) if CAPSULES[i].frame <= CAPSULES[j].frame else (j, i)
            fn, ff = CAPSULES[near].frame, CAPSULES[far].frame
            first = fn + 1 if axial[near] else fn
            rp[k, first:ff] = R[far, first:ff]
        self.R_rows = np.concatenate([rs, rp])            # (rows, 6)
        self.half_len = 0.5 * np.linalg.norm(
            np.array([c.p1 for c in CAPSULES], float) - np.array([c.p0 for c in CAPSULES],
                                                                  float), axis=1)

    # ------------------------------------------------------------------ margins

    def margins(self, Q) -> np.ndarray:
        """(N, rows) lower-bound margins (m); all >= 0 means q is valid."""
        Q = np.atleast_2d(np.asarray(Q, float))
        a, b, r = self.robot.link_capsules(Q)
        return np.concatenate([self._scene(a, b, r), self._self(a, b, r)], axis=1)

    def _scene(self, a, b, r):
        idx = self.scene_caps
        a, b, r = a[:, idx], b[:, idx], r[idx]
        n, L = a.shape[:2]
        smin, smax = np.minimum(a, b), np.maximum(a, b)
        off = r[None, :] + self.d_obs
        thr = self.refine_below
        # table
        mt = _axis_sep(smin, smax, self.table_lo, self.table_hi) - off
        ii, ll = np.nonzero(mt < thr)
        if ii.size:
            mt[ii, ll] = segment_box_distance(a[ii, ll], b[ii, ll], self.table_lo,
                                              self.table_hi) - off[0, ll]
        # cans: the union box first, single cans only for capsules near it
        mc = _axis_sep(smin, smax, self.union_lo, self.union_hi) - off
        ii, ll = np.nonzero(mc < thr)
        if ii.size:
            lb = _axis_sep(smin[ii, ll, None], smax[ii, ll, None], self.can_lo[None],
                           self.can_hi[None]) - off[0, ll, None]           # (M, C)
            jj, cc = np.nonzero(lb < thr)
            if jj.size:
                lb[jj, cc] = segment_box_distance(
                    a[ii[jj], ll[jj]], b[ii[jj], ll[jj]], self.can_lo[cc],
                    self.can_hi[cc]) - off[0, ll[jj]]
            mc[ii, ll] = lb.min(axis=1)
        return np.minimum(mt, mc)

    def _self(self, a, b, r):
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        off = r[i] + r[j] + SELF_MARGIN
        # bounding spheres of the two segments first
        mid = 0.5 * (a + b)
        dm = mid[:, i] - mid[:, j]
        m = np.sqrt(dm[..., 0] ** 2 + dm[..., 1] ** 2 + dm[..., 2] ** 2) - (
            self.half_len[i] + self.half_len[j] + off)
        nn, pp = np.nonzero(m < self.refine_below)
        if nn.size:
            ii, jj = i[pp], j[pp]
            m[nn, pp] = segment_segment_distance(a[nn, ii], b[nn, ii], a[nn, jj],
                                                 b[nn, jj]) - off[pp]
        return m

    def rates(self, dQ) -> np.ndarray:
        """(E, rows): how fast each margin can fall per unit t along q_a + t dQ."""
        return np.abs(np.atleast_2d(dQ)) @ self.R_rows.T

    # ------------------------------------------------------------------ edges

    def check_edges(self, qa, qb, ma=None, mb=None, min_step: float = 1e-3,
                    progress=None) -> tuple:
        """Certify straight joint-space edges qa[e] -> qb[e] (E, 6).

        ``ma``/``mb`` are the end margins if known (the roadmap has them for its nodes).
        Returns (valid (E,) bool, stats dict with evaluated configurations and rounds).
        """
        qa = np.atleast_2d(np.asarray(qa, float))
        qb = np.atleast_2d(np.asarray(qb, float))
        E = qa.shape[0]
        ma = self.margins(qa) if ma is None else ma
        mb = self.margins(qb) if mb is None else mb
        dq = qb - qa
        rate = self.rates(dq)
        span = np.abs(dq).max(axis=1)
        valid = (ma.min(axis=1) >= 0) & (mb.min(axis=1) >= 0)
        e = np.nonzero(valid)[0]
        ta = np.zeros(e.size)
        tb = np.ones(e.size)
        MA, MB = ma[e], mb[e]
        evaluated = 0
        rounds = 0
        while e.size:
            w = tb - ta
            need = ((MA + MB) < rate[e] * w[:, None]).any(axis=1) & valid[e]
            e, ta, tb, MA, MB, w = e[need], ta[need], tb[need], MA[need], MB[need], w[need]
            fine = w * span[e] < min_step
            if fine.any():
                valid[e[fine]] = False
                keep = ~fine
                e, ta, tb, MA, MB = e[keep], ta[keep], tb[keep], MA[keep], MB[keep]
            if not e.size:
                break
            rounds += 1
            tm = 0.5 * (ta + tb)
            mm = self.margins(qa[e] + tm[:, None] * dq[e])
            evaluated += e.size
            bad = (mm < 0).any(axis=1)
            valid[e[bad]] = False
            keep = ~bad
            e, ta, tb, tm, MA, MB, mm = (x[keep] for x in (e, ta, tb, tm, MA, MB, mm))
            e = np.concatenate([e, e])
            ta, tb = np.concatenate([ta, tm]), np.concatenate([tm, tb])
            MA, MB = np.concatenate([MA, mm]), np.concatenate([mm, MB])
            if progress is not None:
                progress(rounds, e.size)
        return valid, {"evaluated": int(evaluated), "rounds": rounds}
