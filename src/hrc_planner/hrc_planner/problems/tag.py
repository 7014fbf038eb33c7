"""Tag as the C++ DESPOT example defines it.

A 29-cell map (5 rows x 10 columns; in the top three rows only columns 5-7
are open).  State (K, 1) int64: the pair code robot * 29 + opponent (one
column keeps a step to a few table look-ups).  Actions 0 North,
1 East, 2 South, 3 West, 4 Tag.  Observation: the robot's cell, or SAME (29)
when robot and opponent share a cell; no noise.
Bounds: upper "SP" (shortest-path distance d: -(1 - g^d)/(1 - g) + 10 g^d),
lower "MODE-MDP" rollouts (each belief node acts as the fully observed MDP
policy would in its most likely state).
"""

from __future__ import annotations

import numpy as np

from ..despot.model import Model

MAP = [
    '#####...##',
    '#####...##',
    '#####...##',
    '..........',
    '..........',
]
TAG = 4
_MOVES = [(-1, 0), (0, 1), (1, 0), (0, -1)]   # (drow, dcol): N, E, S, W


class Tag(Model):
    batched_actions = True
    num_actions = 5

    def __init__(self, discount: float = 0.95):
        self.discount = discount
        cells = [(r, c) for r, row in enumerate(MAP) for c, ch in enumerate(row) if ch == '.']
        self.cells = cells
        self.num_cells = nc = len(cells)
        self.SAME = nc
        index = {rc: i for i, rc in enumerate(cells)}
        nb = np.empty((nc, 5), dtype=np.int64)
        for i, (r, c) in enumerate(cells):
            for a, (dr, dc) in enumerate(_MOVES):
                nb[i, a] = index.get((r + dr, c + dc), i)
            nb[i, TAG] = i
        self._nb = nb
        self._build_opponent(index)
        self._dist = self._shortest_paths()
        g = discount
        d = self._dist
        self._sp_bound = -(1.0 - g ** d) / (1.0 - g) + 10.0 * g ** d
        self._sp_bound_pair = self._sp_bound.reshape(-1)
        self._policy = self._mdp_policy()
        self._build_step_tables()
        self._build_rollout_tables()

    def _build_opponent(self, index):
        """Cumulative distribution of the opponent's next cell per (robot, opponent)."""
        nc = self.num_cells
        nxt = np.zeros((nc * nc, 5), dtype=np.int64)
        cum = np.ones((nc * nc, 5))
        for rob, (rr, rcol) in enumerate(self.cells):
            for opp, (orow, ocol) in enumerate(self.cells):
                outs = []
                if ocol == rcol:
                    outs += [((0, 1), 0.2), ((0, -1), 0.2)]
                else:
                    outs.append(((0, 1 if ocol > rcol else -1), 0.4))
                if orow == rr:
                    outs += [((1, 0), 0.2), ((-1, 0), 0.2)]
                else:
                    outs.append(((1 if orow > rr else -1, 0), 0.4))
                outs.append(((0, 0), 0.2))
                p = rob * nc + opp
                acc = 0.0
                for j, ((dr, dc), pr) in enumerate(outs):
                    nxt[p, j] = index.get((orow + dr, ocol + dc), opp)
                    acc += pr
                    cum[p, j] = acc
                for j in range(len(outs), 5):
                    nxt[p, j] = opp
                    cum[p, j] = 2.0
                cum[p, len(outs) - 1] = 2.0   # absorb rounding: the last outcome closes
        self._opp_next = nxt
        self._opp_cum = cum
        # exact probabilities for the MDP: prob[p, j]
        prob = np.diff(np.concatenate((np.zeros((nc * nc, 1)), np.minimum(cum, 1.0)), axis=1), axis=1)
        self._opp_prob = prob
        # _opp5[p * 5 + b]: the opponent's next cell when the random number is in [b/5, (b+1)/5)
        mids = (np.arange(5) + 0.5) / 5.0
        j = (mids[None, :, None] >= cum[:, None, :]).sum(axis=2)
        self._opp5 = np.take_along_axis(nxt, j, axis=1).reshape(-1)

    def _build_step_tables(self):
        nc = self.num_cells
        pairs = np.arange(nc * nc)
        rob, opp = pairs // nc, pairs % nc
        pa_rob = np.repeat(rob, 5)
        pa_opp = np.repeat(opp, 5)
        pa_act = np.tile(np.arange(5), nc * nc)
        caught = (pa_act == TAG) & (pa_rob == pa_opp)
        self._caught_pa = caught
        self._reward_pa = np.where(pa_act == TAG, np.where(caught, 10.0, -10.0), -1.0)
        nrob = self._nb[pa_rob, pa_act]
        # the opponent moves from the positions before the robot's move
        opp_next = self._opp5.reshape(nc * nc, 5)[np.repeat(pairs, 5)]     # (pa, bucket)
        self._next_pair = (nrob[:, None] * nc + opp_next).reshape(-1)
        self._obs_pair = np.where(rob == opp, self.SAME, rob).astype(np.int64)

    def _build_rollout_tables(self):
        """Step tables with one extra absorbing pair code (caught opponents),
        so fused rollouts never compact their arrays."""
        nc2 = self.num_cells * self.num_cells
        absorb = nc2
        nxt = self._next_pair.reshape(nc2 * 5, 5).copy()
        nxt[self._caught_pa] = absorb
        self._roll_next = np.concatenate((nxt.reshape(-1), np.full(25, absorb)))
        self._roll_reward = np.concatenate((self._reward_pa, np.zeros(5)))
        self._roll_policy = np.concatenate((self._policy, [0]))
        self._roll_disc = self.discount ** np.arange(200)

    def rollout(self, states, randoms, groups, n_groups):
        """MODE-MDP rollouts of all groups at once (see Model.rollout)."""
        T, n = randoms.shape
        nc2 = self.num_cells * self.num_cells
        width = nc2 + 1
        p = states[:, 0].copy()
        buckets = (randoms * 5.0).astype(np.int64)
        pa_hist = np.empty((T, n), dtype=np.int64)
        nxt_tab, pol = self._roll_next, self._roll_policy
        single = n_groups == 1
        if not single:
            goff = groups * width
            size = n_groups * width
        used = T
        for t in range(T):
            if single:
                counts = np.bincount(p, minlength=width)
                counts[nc2] = -1
                pa = p * 5 + pol[counts.argmax()]
            else:
                counts = np.bincount(goff + p, minlength=size).reshape(n_groups, width)
                counts[:, nc2] = -1
                pa = p * 5 + pol[counts.argmax(axis=1)][groups]
            pa_hist[t] = pa
            p = nxt_tab[pa * 5 + buckets[t]]
            if t % 8 == 7 and (p == nc2).all():
                used = t + 1
                break
        if T > len(self._roll_disc):
            self._roll_disc = self.discount ** np.arange(T)
        vals = self._roll_disc[:used] @ self._roll_reward[pa_hist[:used]]
        return np.bincount(groups, weights=vals, minlength=n_groups)

    def _shortest_paths(self):
        nc = self.num_cells
        dist = np.full((nc, nc), 10 ** 6, dtype=np.int64)
        for s in range(nc):
            dist[s, s] = 0
            frontier = [s]
            while frontier:
                nxt = []
                for u in frontier:
                    for a in range(4):
                        w = self._nb[u, a]
                        if dist[s, w] > dist[s, u] + 1:
                            dist[s, w] = dist[s, u] + 1
                            nxt.append(w)
                frontier = nxt
        return dist

    def _mdp_policy(self):
        """Fully observed MDP policy per (robot, opponent) pair, by value iteration."""
        nc = self.num_cells
        g = self.discount
        pairs = np.arange(nc * nc)
        rob = pairs // nc
        opp = pairs % nc
        V = np.zeros(nc * nc)
        Q = np.zeros((nc * nc, 5))
        for _ in range(3000):
            for a in range(5):
                nr = self._nb[rob, a]
                succ = nr[:, None] * nc + self._opp_next
                ev = (self._opp_prob * V[succ]).sum(axis=1)
                if a == TAG:
                    Q[:, a] = np.where(rob == opp, 10.0, -10.0 + g * ev)
                else:
                    Q[:, a] = -1.0 + g * ev
            nv = Q.max(axis=1)
            if np.max(np.abs(nv - V)) < 1e-10:
                V = nv
                break
            V = nv
        self.mdp_value = V
        return Q.argmax(axis=1)

    # --------------------------------------------------------------- model
    def step(self, states, action, randoms):
        # every opponent outcome probability is a multiple of 0.2, so the
        # whole step is table look-ups on (pair, action, fifth of the random)
        pa = states[:, 0] * 5 + action
        nxt = self._next_pair[pa * 5 + (randoms * 5.0).astype(np.int64)]
        return nxt[:, None], self._reward_pa[pa], self._obs_pair[nxt], self._caught_pa[pa]

    def decode(self, states):
        """(robot cells, opponent cells) of a state batch."""
        return states[:, 0] // self.num_cells, states[:, 0] % self.num_cells

    def encode(self, rob, opp):
        return (np.asarray(rob, dtype=np.int64) * self.num_cells + opp).reshape(-1, 1)

    def initial_belief(self, rng, n):
        return rng.integers(0, self.num_cells * self.num_cells, size=(n, 1))

    def recover_belief(self, rng, n, action, obs):
        """The robot's cell is known unless obs is SAME; there the opponent
        is with it.  Without a robot cell (SAME), fall back to the prior."""
        if obs == self.SAME:
            return None
        others = np.delete(np.arange(self.num_cells), obs)
        return self.encode(np.full(n, obs), rng.choice(others, size=n))

    def default_action(self, states, depth, groups=None):
        """MODE-MDP: each group acts as the MDP policy would in its most likely
        (robot, opponent) state, ties to the lowest index."""
        nc2 = self.num_cells * self.num_cells
        pair = states[:, 0]
        if groups is None:
            mode = np.bincount(pair, minlength=nc2).argmax()
            return np.full(len(states), self._policy[mode], dtype=np.int64)
        G = int(groups.max()) + 1
        counts = np.bincount(groups * nc2 + pair, minlength=G * nc2).reshape(G, nc2)
        return self._policy[counts.argmax(axis=1)][groups]

    def upper_bound(self, states):
        return self._sp_bound_pair[states[:, 0]]
