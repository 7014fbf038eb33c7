"""Particle belief: rejection, weighting, terminal particles, depletion."""

import numpy as np

from hrc_planner.despot import ParticleBelief
from hrc_planner.problems.rocksample import GOOD, RockSample
from hrc_planner.problems.tag import Tag
from hrc_planner.problems.tiger import LISTEN, Tiger


def test_rejection_keeps_only_consistent_particles():
    """Tag observes the robot's cell: after a move every particle agrees on it."""
    model = Tag()
    rng = np.random.default_rng(0)
    belief = ParticleBelief.from_prior(model, rng, 3000)
    true = model.encode([20], [3])
    nxt, _, obs, _ = model.step(true, 0, np.array([0.5]))
    info = belief.update(0, int(obs[0]))
    assert not info['depleted']
    rob, _ = model.decode(belief.particles)
    assert (rob == model.decode(nxt)[0][0]).all()
    assert belief.weights.sum() == np.float64(1.0) or abs(belief.weights.sum() - 1) < 1e-12


def test_weighting_by_obs_probability():
    """RockSample's Check is noisy: particles are weighted, none rejected,
    and the belief in the checked rock moves toward the observation."""
    model = RockSample()
    rng = np.random.default_rng(1)
    belief = ParticleBelief.from_prior(model, rng, 4000, resample_fraction=0.0)
    rock = 1                         # at (0, 1), distance 2 from the start
    before = np.sum(belief.weights * ((model.decode(belief.particles)[2] >> rock) & 1))
    belief.update(5 + rock, GOOD)
    after = np.sum(belief.weights * ((model.decode(belief.particles)[2] >> rock) & 1))
    assert abs(before - 0.5) < 0.05
    eta = model._eta[0, 3, rock]
    assert abs(after - eta) < 0.02          # Bayes: P(good | says good) = eta
    assert (belief.weights > 0).all()


def test_terminal_particles_dropped():
    """A particle that ends the episode cannot explain an episode that goes on."""
    model = RockSample()
    rng = np.random.default_rng(2)
    particles = model.initial_belief(rng, 10)
    _, y, mask = model.decode(particles)
    particles[:5] = model.encode(np.full(5, 6), y[:5], mask[:5])   # these exit east
    belief = ParticleBelief(model, particles, rng, resample_fraction=0.0)
    belief.update(1, 0)
    assert belief.weights[:5].sum() == 0 and abs(belief.weights[5:].sum() - 1) < 1e-12


def test_depletion_recovers_with_model_function():
    """All particles rejected -> rebuilt by Tag.recover_belief, consistent
    with the observation, and counted."""
    model = Tag()
    rng = np.random.default_rng(3)
    belief = ParticleBelief(model, model.encode(np.full(100, 20), np.full(100, 0)), rng)
    # every particle's robot moves to the same cell; observe a different cell
    nxt, _, obs, _ = model.step(belief.particles[:1], 0, np.array([0.1]))
    impossible = (int(obs[0]) + 5) % model.num_cells
    info = belief.update(0, impossible)
    assert info['depleted'] and belief.depletions == 1
    rob, opp = model.decode(belief.particles)
    assert len(belief.particles) == 100
    assert (rob == impossible).all() and (opp != impossible).all()


def test_depletion_falls_back_to_prior():
    """Without recover_belief the belief restarts from the prior."""
    model = Tiger()
    rng = np.random.default_rng(4)
    belief = ParticleBelief(model, model.initial_belief(rng, 50), rng)
    info = belief.update(LISTEN, 7)       # no particle can observe code 7
    assert info['depleted'] and belief.depletions == 1
    assert len(belief.particles) == 50 and (belief.particles[:, 1] == 0).all()
    assert abs(belief.weights.sum() - 1) < 1e-12


def test_resampling_restores_equal_weights():
    model = Tiger(horizon=10)
    rng = np.random.default_rng(5)
    belief = ParticleBelief.from_prior(model, rng, 1000, resample_fraction=1.0)
    for _ in range(4):                   # hear "left" four times
        info = belief.update(LISTEN, 0)
        assert info['ess'] < 1000        # unequal weights ...
        assert np.allclose(belief.weights, 1.0 / 1000)   # ... resampled away
    # Bayes: 0.85^4 / (0.85^4 + 0.15^4) = 0.999
    assert np.mean(belief.particles[:, 0] == 0) > 0.99
