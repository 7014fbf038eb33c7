"""RockSample(n, k) as the C++ DESPOT example defines it.

State (K, 1) int64 code ((x * n + y) << k) | mask, with x east, y north and
bit i of mask set when rock i is good (``encode`` / ``decode`` convert); one
column keeps a step to table look-ups on (cell, action).
Actions: 0 North, 1 East, 2 South, 3 West, 4 Sample, 5 + i Check(rock i).
Bounds: lower "EAST" (leave east at once: 10 gamma^(n - x - 1)), upper "MDP"
(the fully observed optimal value, by value iteration over all states).
"""

from __future__ import annotations

import numpy as np

from ..despot.model import Model

NONE, GOOD, BAD = 0, 1, 2

LAYOUTS = {
    (7, 8): ((0, 3), [(2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6)]),
    (11, 11): ((0, 5), [(0, 3), (0, 7), (1, 8), (2, 4), (3, 3), (3, 8), (4, 3), (5, 8),
                        (6, 1), (9, 3), (9, 9)]),
}

_DX = np.array([0, 1, 0, -1], dtype=np.int64)
_DY = np.array([1, 0, -1, 0], dtype=np.int64)


class RockSample(Model):
    batched_actions = True

    def __init__(self, n: int = 7, k: int = 8, discount: float = 0.95,
                 half_efficiency_distance: float = 20.0):
        self.n, self.k = n, k
        self.start, self.rocks = LAYOUTS[(n, k)]
        self.rocks = np.asarray(self.rocks, dtype=np.int64)
        self.discount = discount
        self.num_actions = 5 + k
        self._rock_at = np.full((n, n), -1, dtype=np.int64)
        for i, (x, y) in enumerate(self.rocks):
            self._rock_at[x, y] = i
        gx, gy = np.meshgrid(np.arange(n), np.arange(n), indexing='ij')
        dist = np.hypot(gx[..., None] - self.rocks[:, 0], gy[..., None] - self.rocks[:, 1])
        # eta[x, y, i]: probability that Check(i) from (x, y) reports the truth
        self._eta = (1.0 + 2.0 ** (-dist / half_efficiency_distance)) / 2.0
        self._value = self._mdp_values()
        self._value_flat = self._value.reshape(-1)     # indexed by the state code
        self._east_value = 10.0 * discount ** (n - np.arange(n) - 1)
        self._mask_all = (1 << k) - 1
        self._build_tables()

    # --------------------------------------------------------------- model
    def encode(self, x, y, mask):
        x = np.asarray(x, dtype=np.int64)
        return (((x * self.n + y) << self.k) | np.asarray(mask, dtype=np.int64)).reshape(-1, 1)

    def decode(self, states):
        """(x, y, mask) arrays of a state batch."""
        code = states[:, 0]
        cell = code >> self.k
        return cell // self.n, cell % self.n, code & ((1 << self.k) - 1)

    def _build_tables(self):
        """Per (cell, action) look-up tables of the dynamics."""
        n, k, na = self.n, self.k, self.num_actions
        cells = n * n
        next_cell = np.zeros((cells, na), dtype=np.int64)
        base_reward = np.zeros((cells, na))
        terminal = np.zeros((cells, na), dtype=bool)
        bit = np.zeros((cells, na), dtype=np.int64)        # rock sampled or checked
        sample_rock = np.zeros((cells, na), dtype=np.int64)  # 1 where Sample hits a rock
        eta = np.full((cells, na), 2.0)                     # > 1: not a Check
        for x in range(n):
            for y in range(n):
                c = x * n + y
                next_cell[c, :] = c
                for a in range(4):
                    nx, ny = x + _DX[a], y + _DY[a]
                    if nx >= n:
                        base_reward[c, a] = 10.0
                        terminal[c, a] = True
                    elif nx < 0 or ny < 0 or ny >= n:
                        base_reward[c, a] = -100.0
                    else:
                        next_cell[c, a] = nx * n + ny
                r = self._rock_at[x, y]
                if r < 0:
                    base_reward[c, 4] = -100.0
                else:
                    bit[c, 4] = r
                    sample_rock[c, 4] = 1
                for i in range(k):
                    bit[c, 5 + i] = i
                    eta[c, 5 + i] = self._eta[x, y, i]
        self._t_next = (next_cell << k).reshape(-1)
        self._t_reward = base_reward.reshape(-1)
        self._t_terminal = terminal.reshape(-1)
        self._t_bit = bit.reshape(-1)
        self._t_sample = sample_rock.reshape(-1)
        self._t_eta = eta.reshape(-1)

    def step(self, states, action, randoms):
        code = states[:, 0]
        mask = code & self._mask_all
        pa = (code >> self.k) * self.num_actions + action
        bit = self._t_bit[pa]
        good = (mask >> bit) & 1
        sampled = good & self._t_sample[pa]            # Sample on a good rock
        # Sample on a rock: +10 if good else -10 (base reward 0 there)
        reward = self._t_reward[pa] + (10.0 * self._t_sample[pa]) * (2 * good - 1)
        eta = self._t_eta[pa]
        # Check: GOOD (1) or BAD (2), truthful with probability eta; NONE (0) otherwise
        obs = (eta <= 1.0) * (1 + (good ^ (randoms < eta)))
        nxt = self._t_next[pa] | (mask & ~(sampled << bit))
        return nxt[:, None], reward, obs, self._t_terminal[pa]

    def obs_probability(self, next_states, action, obs):
        action = int(action)
        if action < 5:
            return np.full(len(next_states), 1.0 if obs == NONE else 0.0)
        if obs == NONE:
            return np.zeros(len(next_states))
        i = action - 5
        x, y, m = self.decode(next_states)
        eta = self._eta[x, y, i]
        good = ((m >> i) & 1) == 1
        return np.where(good == (obs == GOOD), eta, 1.0 - eta)

    def initial_belief(self, rng, n):
        return self.encode(np.full(n, self.start[0]), self.start[1], rng.integers(0, 1 << self.k, size=n))

    def default_action(self, states, depth, groups=None):
        return np.ones(len(states), dtype=np.int64)   # East

    def lower_bound(self, states):
        x = (states[:, 0] >> self.k) // self.n
        return self._east_value[x]

    def upper_bound(self, states):
        return self._value_flat[states[:, 0]]

    # ------------------------------------------------------------- helpers
    def _mdp_values(self):
        """Fully observed optimal value V[x, y, mask] by value iteration."""
        n, k, g = self.n, self.k, self.discount
        V = np.zeros((n, n, 1 << k))
        masks = np.arange(1 << k)
        rock_at = self._rock_at
        for _ in range(2000):
            best = np.full_like(V, -np.inf)
            # moves
            for dx, dy in zip(_DX, _DY):
                for x in range(n):
                    nx = x + dx
                    if nx >= n:
                        q = np.full((n, 1 << k), 10.0)
                    elif nx < 0:
                        q = -100.0 + g * V[x]
                    else:
                        q = np.empty((n, 1 << k))
                        for y in range(n):
                            ny = y + dy
                            if 0 <= ny < n:
                                q[y] = g * V[nx, ny]
                            else:
                                q[y] = -100.0 + g * V[x, y]
                    np.maximum(best[x], q, out=best[x])
            # sample
            for x in range(n):
                for y in range(n):
                    r = rock_at[x, y]
                    if r < 0:
                        q = -100.0 + g * V[x, y]
                    else:
                        good = ((masks >> r) & 1) == 1
                        q = np.where(good, 10.0 + g * V[x, y, masks & ~(1 << r)], -10.0 + g * V[x, y])
                    np.maximum(best[x, y], q, out=best[x, y])
            # checking is free information the MDP already has: V >= g V
            np.maximum(best, g * V, out=best)
            if np.max(np.abs(best - V)) < 1e-10:
                V = best
                break
            V = best
        return V
