"""The generative model interface that DESPOT sees a POMDP through.

A model steps a *batch* of K scenarios in one call, so the solver's per-node
work is a handful of numpy calls instead of K Python calls.  States are numpy
arrays whose first axis is the scenario (shape (K, D), any dtype); the solver
only indexes them along that axis and never looks inside.

Observations are int64 codes, one per scenario: the tree branches on equal
codes, so a model with continuous observations discretizes (and may hash)
them into integers.
"""

from __future__ import annotations

import numpy as np


class Model:
    """Base class (and documentation) of a DESPOT model.

    Subclasses must set ``num_actions`` and ``discount`` and implement
    :meth:`step`, :meth:`initial_belief`, :meth:`default_action` and
    :meth:`upper_bound`.  The optional hooks are left as ``None`` here so that
    the solver and the belief can test for them with ``getattr``.
    """

    #: number of actions; actions are the ints 0 .. num_actions - 1
    num_actions: int = 0
    #: discount factor gamma in (0, 1]
    discount: float = 0.95
    #: True when :meth:`step` and :meth:`default_action` accept an int64
    #: action array (one action per scenario).  Lets the solver step all
    #: actions of a node expansion, and mixed rollout actions, in one call;
    #: without it the solver calls :meth:`step` once per distinct action.
    batched_actions: bool = False

    #: Optional ``lower_bound(states) -> (K,)``: per-scenario undiscounted
    #: value of some policy from each state (it must be achievable by a policy
    #: that uses only the history, e.g. "go east").  When set it replaces the
    #: default-policy rollouts.
    lower_bound = None

    #: Optional ``rollout(states, randoms, groups, n_groups) -> (n_groups,)``:
    #: a fused, faster equivalent of the solver's default-policy rollout.
    #: ``randoms`` is (T, n): row t holds each scenario's random number for
    #: the t-th rollout step; the result is, per group, the sum over its
    #: scenarios of sum_t gamma^t r_t following :meth:`default_action` with
    #: terminal scenarios dropped.  It must give what the generic rollout
    #: gives (tests compare the two); the solver applies gamma^depth.
    rollout = None

    #: Optional ``obs_probability(next_states, action, obs) -> (K,)``: the
    #: likelihood of observation code ``obs`` after ``action`` led to each of
    #: ``next_states``.  When set, the particle belief *weights* particles by
    #: it (noisy observations, e.g. RockSample's Check); when None it *rejects*
    #: particles whose sampled observation differs (deterministic observations).
    obs_probability = None

    def step(self, states, action, randoms):
        """Advance a batch of scenarios by one action.

        states: (K, D) array; action: int (or (K,) int64 if batched_actions);
        randoms: (K,) float64 uniform in [0, 1), one per scenario, the only
        source of randomness (so a scenario is reproducible).
        Returns (next_states (K, D), rewards (K,) float64, obs (K,) int64,
        terminal (K,) bool).  Terminal next states are never stepped again.
        """
        raise NotImplementedError

    def initial_belief(self, rng: np.random.Generator, n: int):
        """n states drawn from the initial belief (equal weights)."""
        raise NotImplementedError

    def legal_actions(self, state=None):
        """Actions the solver may choose; the default is all of them."""
        return range(self.num_actions)

    def default_action(self, states, depth: int, groups=None):
        """Rollout (default) policy: one action per scenario, (K,) int64.

        ``groups`` (K,) int64 labels in [0, groups.max()] mark which scenarios
        share a belief node (the same action-observation history); a policy
        may use what a group has in common (its observed part, or the group's
        most likely state, as Tag's MODE-MDP does) but not a scenario's hidden
        state, or the rollout value is not a lower bound.  None means one group.
        """
        raise NotImplementedError

    def upper_bound(self, states):
        """(K,) per-scenario upper bound of the undiscounted value from each
        state (e.g. the fully observed MDP's value)."""
        raise NotImplementedError

    def recover_belief(self, rng: np.random.Generator, n: int, action: int, obs: int):
        """n states consistent with (action, obs) when every particle was
        rejected; return None to let the belief resample the prior instead."""
        return None


def rollout_groups(groups, n):
    """Normalize a ``groups`` argument: None means all n scenarios in group 0."""
    if groups is None:
        return np.zeros(n, dtype=np.int64)
    return groups
