"""A deterministic chain: the smallest problem with an exactly known value.

Cells 0 .. n-1, start at 0, observation = the cell.  Action 0 stays (-1),
action 1 moves right (-1, or +10 on reaching the last cell, which ends the
episode).  The default policy stays, so the lower bound starts pessimistic;
the upper bound is 10.  ``num_actions=1`` keeps only "right" (a
single-action problem); ``tight=True`` gives bounds that already meet.
"""

from __future__ import annotations

import numpy as np

from ..despot.model import Model


class Chain(Model):
    batched_actions = True

    def __init__(self, n: int = 6, discount: float = 0.95, num_actions: int = 2, tight: bool = False):
        self.n = n
        self.discount = discount
        self.num_actions = num_actions
        self.tight = tight
        if tight:
            self.lower_bound = self._exact_lower
            self.upper_bound = self._exact_upper

    def step(self, states, action, randoms):
        a = np.asarray(action, dtype=np.int64)
        if self.num_actions == 1:
            a = np.ones_like(a)     # the only action moves right
        pos = np.minimum(states[:, 0] + a, self.n - 1)
        terminal = pos == self.n - 1
        reward = np.where(terminal, 10.0, -1.0)
        return pos[:, None], reward, pos.astype(np.int64), terminal

    def initial_belief(self, rng, n):
        return np.zeros((n, 1), dtype=np.int64)

    def default_action(self, states, depth, groups=None):
        # tight bounds are the value of walking right, so that is the default
        # policy then; otherwise the (bad) default stays put
        return np.full(len(states), 1 if self.tight and self.num_actions > 1 else 0, dtype=np.int64)

    def upper_bound(self, states):
        return np.full(len(states), 10.0)

    def exact_value(self, pos: int = 0) -> float:
        """Optimal discounted return from ``pos``: walk right."""
        steps = self.n - 1 - pos
        g = self.discount
        return -sum(g ** t for t in range(steps - 1)) + 10.0 * g ** (steps - 1)

    def _exact_lower(self, states):
        return np.array([self.exact_value(int(p)) for p in states[:, 0]])

    def _exact_upper(self, states):
        return self._exact_lower(states)
