"""Tiger with a horizon: a tiny POMDP whose exact value is computable.

State (K, 2) int64: tiger side (0 left, 1 right), time step.  Actions 0 Listen
(-1; hears the tiger's side correctly with probability 0.85), 1 Open left,
2 Open right (+10 on the tiger-free door, -100 on the tiger's; the episode
ends).  The episode also ends after ``horizon`` steps, which makes every
scenario tree finite, so tests can enumerate it exactly.
The model steps one action per call (``batched_actions`` False) to exercise
the solver's per-action path.
"""

from __future__ import annotations

import numpy as np

from ..despot.model import Model

LISTEN, OPEN_LEFT, OPEN_RIGHT = 0, 1, 2
NONE = 2


class Tiger(Model):
    num_actions = 3

    def __init__(self, horizon: int = 4, discount: float = 0.95, accuracy: float = 0.85):
        self.horizon = horizon
        self.discount = discount
        self.accuracy = accuracy

    def step(self, states, action, randoms):
        action = int(action)
        side = states[:, 0]
        t = states[:, 1] + 1
        K = len(states)
        if action == LISTEN:
            reward = np.full(K, -1.0)
            obs = np.where(randoms < self.accuracy, side, 1 - side)
            terminal = t >= self.horizon
        else:
            opened = action - 1          # 0 left, 1 right
            reward = np.where(side == opened, -100.0, 10.0)
            obs = np.full(K, NONE, dtype=np.int64)
            terminal = np.ones(K, dtype=bool)
        return np.stack((side, t), axis=1), reward, obs.astype(np.int64), terminal

    def obs_probability(self, next_states, action, obs):
        if int(action) != LISTEN:
            return np.full(len(next_states), 1.0 if obs == NONE else 0.0)
        if obs not in (0, 1):
            return np.zeros(len(next_states))
        return np.where(next_states[:, 0] == obs, self.accuracy, 1.0 - self.accuracy)

    def initial_belief(self, rng, n):
        return np.stack((rng.integers(0, 2, size=n), np.zeros(n, dtype=np.int64)), axis=1)

    def default_action(self, states, depth, groups=None):
        return np.full(len(states), LISTEN, dtype=np.int64)

    def upper_bound(self, states):
        return np.full(len(states), 10.0)

    def exact_value(self, p_left: float = 0.5, t: int = 0) -> float:
        """Optimal expected discounted return from belief P(left) at time t."""
        if t >= self.horizon:
            return 0.0
        g, acc = self.discount, self.accuracy
        open_left = p_left * -100.0 + (1 - p_left) * 10.0
        open_right = (1 - p_left) * -100.0 + p_left * 10.0
        listen = -1.0
        for heard_left in (True, False):
            pl = acc if heard_left else 1 - acc
            po = p_left * pl + (1 - p_left) * (1 - pl)
            listen += g * po * self.exact_value(p_left * pl / po, t + 1)
        return max(listen, open_left, open_right)
