"""Generic DESPOT online POMDP solver (pure Python + numpy, no ROS)."""

from .belief import ParticleBelief
from .model import Model
from .runner import PomdpEpisode, run_pomdp_episode
from .solver import Despot, DespotConfig, SearchResult, SearchStats

__all__ = ['Model', 'Despot', 'DespotConfig', 'SearchResult', 'SearchStats',
           'ParticleBelief', 'run_pomdp_episode', 'PomdpEpisode']
