"""Tag as the C++ DESPOT example defines it.

A 29-cell map (5 rows x 10 columns; in the top three rows only columns 5-7
are open).  State (K, 2) int64: robot cell, opponent cell.  Actions 0 North,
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
        self._policy = self._mdp_policy()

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
        rob = states[:, 0]
        opp = states[:, 1]
        K = len(states)
        a = np.broadcast_to(np.asarray(action, dtype=np.int64), (K,))
        is_tag = a == TAG
        caught = is_tag & (rob == opp)
        reward = np.where(is_tag, np.where(caught, 10.0, -10.0), -1.0)
        p = rob * self.num_cells + opp
        j = (randoms[:, None] >= self._opp_cum[p]).sum(axis=1)
        nopp = self._opp_next[p, j]
        nrob = self._nb[rob, a]
        obs = np.where(nrob == nopp, self.SAME, nrob)
        return np.stack((nrob, nopp), axis=1), reward, obs, caught

    def initial_belief(self, rng, n):
        return rng.integers(0, self.num_cells, size=(n, 2))

    def recover_belief(self, rng, n, action, obs):
        """The robot's cell is known unless obs is SAME; there the opponent
        is with it.  Without a robot cell (SAME), fall back to the prior."""
        if obs == self.SAME:
            return None
        s = np.empty((n, 2), dtype=np.int64)
        s[:, 0] = obs
        others = np.delete(np.arange(self.num_cells), obs)
        s[:, 1] = rng.choice(others, size=n)
        return s

    def default_action(self, states, depth, groups=None):
        """MODE-MDP: each group acts as the MDP policy would in its most likely
        (robot, opponent) state, ties to the lowest index."""
        nc2 = self.num_cells * self.num_cells
        pair = states[:, 0] * self.num_cells + states[:, 1]
        if groups is None:
            mode = np.bincount(pair, minlength=nc2).argmax()
            return np.full(len(states), self._policy[mode], dtype=np.int64)
        G = int(groups.max()) + 1
        counts = np.bincount(groups * nc2 + pair, minlength=G * nc2).reshape(G, nc2)
        return self._policy[counts.argmax(axis=1)][groups]

    def upper_bound(self, states):
        return self._sp_bound[states[:, 0], states[:, 1]]
