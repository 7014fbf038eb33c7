"""Closed-loop episodes: plan, act in a simulated world, update the belief.

The world's true state is drawn from the model's initial belief and stepped
with the model itself; the planner only sees the observations.  One seed
fixes everything except what the wall-clock budget makes machine-dependent
(use a trial budget for bit-identical episodes).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .belief import ParticleBelief
from .model import Model
from .solver import Despot, DespotConfig


@dataclass
class PomdpEpisode:
    discounted_return: float = 0.0
    undiscounted_return: float = 0.0
    steps: int = 0
    terminal: bool = False
    actions: list = field(default_factory=list)
    #: wall time of each planning call (scenario sampling + search)
    plan_times_s: list = field(default_factory=list)
    trials: list = field(default_factory=list)
    expanded: list = field(default_factory=list)
    belief_nodes: list = field(default_factory=list)
    depletions: int = 0


def run_pomdp_episode(model: Model, config: DespotConfig, seed: int, *,
                time_per_step: float | None = None, trials_per_step: int | None = None,
                max_steps: int = 90, num_particles: int = 2000) -> PomdpEpisode:
    """One episode of at most ``max_steps`` steps with a fresh belief."""
    world_rng, belief_rng, plan_rng = [np.random.default_rng(s)
                                       for s in np.random.SeedSequence(seed).spawn(3)]
    state = model.initial_belief(world_rng, 1)
    belief = ParticleBelief.from_prior(model, belief_rng, num_particles)
    solver = Despot(model, config)
    out = PomdpEpisode()
    gamma = model.discount
    disc = 1.0
    for _ in range(max_steps):
        t0 = time.perf_counter()
        res = solver.search(belief.particles, plan_rng, weights=belief.weights,
                            time_budget=time_per_step, max_trials=trials_per_step, start_time=t0)
        out.plan_times_s.append(time.perf_counter() - t0)
        a = res.action
        out.actions.append(a)
        out.trials.append(res.stats.trials)
        out.expanded.append(res.stats.expanded)
        out.belief_nodes.append(res.stats.belief_nodes)
        state, r, o, term = model.step(state, a, world_rng.random(1))
        r = float(r[0])
        out.discounted_return += disc * r
        out.undiscounted_return += r
        disc *= gamma
        out.steps += 1
        if bool(term[0]):
            out.terminal = True
            break
        belief.update(a, int(o[0]))
    out.depletions = belief.depletions
    return out
