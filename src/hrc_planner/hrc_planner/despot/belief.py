"""Particle belief for closed-loop planning.

Between planning steps the belief is pushed through the executed action with
the model's own generative step and conditioned on the real observation:

* deterministic observations (the model has no ``obs_probability``):
  particles whose sampled observation differs are *rejected*;
* noisy observations: particles are *weighted* by ``obs_probability``.

Particles that reach a terminal state are dropped (the episode goes on, so
they are inconsistent with it).  When no weight is left (particle depletion)
the belief is rebuilt from ``model.recover_belief`` or, failing that, the
prior; ``depletions`` counts how often.  Resampling (systematic) happens when
the effective sample size falls below ``resample_fraction`` of the particles.
"""

from __future__ import annotations

import numpy as np

from .model import Model


class ParticleBelief:
    def __init__(self, model: Model, particles, rng: np.random.Generator,
                 weights=None, resample_fraction: float = 0.5):
        self.model = model
        self.rng = rng
        self.particles = particles
        self.num_particles = len(particles)
        self.weights = (np.full(self.num_particles, 1.0 / self.num_particles)
                        if weights is None else np.asarray(weights, dtype=np.float64))
        self.resample_fraction = resample_fraction
        self.depletions = 0

    @classmethod
    def from_prior(cls, model: Model, rng: np.random.Generator, n: int, **kw):
        return cls(model, model.initial_belief(rng, n), rng, **kw)

    def effective_size(self) -> float:
        w = self.weights
        return float(w.sum() ** 2 / np.dot(w, w))

    def update(self, action: int, obs: int) -> dict:
        """Condition on (action, obs); returns {'depleted': bool, 'ess': float}."""
        model = self.model
        n = len(self.particles)
        nxt, _, sampled_obs, term = model.step(self.particles, int(action), self.rng.random(n))
        prob_fn = getattr(model, 'obs_probability', None)
        if prob_fn is not None:
            like = np.asarray(prob_fn(nxt, int(action), int(obs)), dtype=np.float64)
        else:
            like = (np.asarray(sampled_obs) == obs).astype(np.float64)
        w = self.weights * like
        w[np.asarray(term, dtype=bool)] = 0.0
        total = w.sum()
        depleted = not total > 0.0
        if depleted:
            self.depletions += 1
            fresh = model.recover_belief(self.rng, self.num_particles, int(action), int(obs))
            if fresh is None:
                fresh = model.initial_belief(self.rng, self.num_particles)
            self.particles = fresh
            self.weights = np.full(self.num_particles, 1.0 / self.num_particles)
            return {'depleted': True, 'ess': float(self.num_particles)}
        self.particles = nxt
        self.weights = w / total
        ess = self.effective_size()
        if ess < self.resample_fraction * self.num_particles:
            self._resample()
        return {'depleted': False, 'ess': ess}

    def _resample(self):
        """Systematic resampling back to num_particles equal weights."""
        n = self.num_particles
        cdf = np.cumsum(self.weights)
        cdf[-1] = 1.0
        pos = (self.rng.random() + np.arange(n)) / n
        idx = np.searchsorted(cdf, pos, side='right')
        np.minimum(idx, len(cdf) - 1, out=idx)
        self.particles = self.particles[idx]
        self.weights = np.full(n, 1.0 / n)
