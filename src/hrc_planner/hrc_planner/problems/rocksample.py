"""RockSample(n, k) as the C++ DESPOT example defines it.

State (K, 3) int64: robot x, robot y, bit mask of the rocks that are good.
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
        na = self.num_actions
        self._dx = np.zeros(na, dtype=np.int64)
        self._dy = np.zeros(na, dtype=np.int64)
        self._dx[:4] = _DX
        self._dy[:4] = _DY
        self._rock_at = np.full((n, n), -1, dtype=np.int64)
        for i, (x, y) in enumerate(self.rocks):
            self._rock_at[x, y] = i
        gx, gy = np.meshgrid(np.arange(n), np.arange(n), indexing='ij')
        dist = np.hypot(gx[..., None] - self.rocks[:, 0], gy[..., None] - self.rocks[:, 1])
        # eta[x, y, i]: probability that Check(i) from (x, y) reports the truth
        self._eta = (1.0 + 2.0 ** (-dist / half_efficiency_distance)) / 2.0
        self._value = self._mdp_values()

    # --------------------------------------------------------------- model
    def step(self, states, action, randoms):
        x = states[:, 0]
        y = states[:, 1]
        m = states[:, 2]
        K = len(states)
        a = np.broadcast_to(np.asarray(action, dtype=np.int64), (K,))
        nx = x + self._dx[a]
        ny = y + self._dy[a]
        reward = np.zeros(K)
        terminal = nx >= self.n
        off = (ny >= self.n) | (ny < 0) | (nx < 0)
        reward[terminal] = 10.0
        reward[off] = -100.0
        nx = np.where(off | terminal, x, nx)
        ny = np.where(off, y, ny)
        nm = m.copy()
        obs = np.zeros(K, dtype=np.int64)
        sample = a == 4
        if sample.any():
            r = self._rock_at[x, y]
            has = sample & (r >= 0)
            good = has & (((m >> np.maximum(r, 0)) & 1) == 1)
            reward[sample] = -100.0
            reward[has] = -10.0
            reward[good] = 10.0
            nm = np.where(good, m & ~(1 << np.maximum(r, 0)), m)
        check = a >= 5
        if check.any():
            ri = np.maximum(a - 5, 0)
            eta = self._eta[x, y, ri]
            good = ((m >> ri) & 1) == 1
            truthful = randoms < eta
            obs = np.where(check, np.where(good == truthful, GOOD, BAD), NONE)
        nxt = np.stack((nx, ny, nm), axis=1)
        return nxt, reward, obs, terminal

    def obs_probability(self, next_states, action, obs):
        action = int(action)
        if action < 5:
            return np.full(len(next_states), 1.0 if obs == NONE else 0.0)
        i = action - 5
        x, y, m = next_states[:, 0], next_states[:, 1], next_states[:, 2]
        eta = self._eta[x, y, i]
        good = ((m >> i) & 1) == 1
        if obs == NONE:
            return np.zeros(len(next_states))
        says_good = obs == GOOD
        return np.where(good == says_good, eta, 1.0 - eta)

    def initial_belief(self, rng, n):
        s = np.empty((n, 3), dtype=np.int64)
        s[:, 0] = self.start[0]
        s[:, 1] = self.start[1]
        s[:, 2] = rng.integers(0, 1 << self.k, size=n)
        return s

    def default_action(self, states, depth, groups=None):
        return np.ones(len(states), dtype=np.int64)   # East

    def lower_bound(self, states):
        return 10.0 * self.discount ** (self.n - states[:, 0] - 1)

    def upper_bound(self, states):
        return self._value[states[:, 0], states[:, 1], states[:, 2]]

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
