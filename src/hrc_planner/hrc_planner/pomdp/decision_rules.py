"""DESPOT's decision rules for the HRC problem, named, defaulted and explained in one place.

The runner's `--[no-]<rule>` flags, the planner node's parameters and the HrcModel keywords
all come from this table, so a rule measured in one is the rule shipped by the others. The
defaults are the shipped rules (src/hrc_planner/README.md, "How the decision rules were
chosen"); HrcModel's own keyword defaults stay the earlier behaviour, for the tests and
benchmarks that pin it.
"""
from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass(frozen=True)
class DecisionRules:
    default_fallback: bool = False
    shield_relative: bool = True
    shield_band_escape: bool = False
    commit_heading: bool = True
    shield_stopping: bool = True
    stopping_margin: float = 0.03

    def model_options(self) -> dict:
        """HrcModel keyword arguments (all rules but the solver's default_fallback)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "default_fallback"}

    @classmethod
    def from_mapping(cls, values) -> "DecisionRules":
        """From a mapping that has every rule by name (ROS parameters, a config's dict)."""
        return cls(**{f.name: rule_type(f.name)(values[f.name]) for f in fields(cls)})


HELP = {
    "default_fallback": "DESPOT returns the default policy's action when the default policy's "
                        "root value beats every searched action's (the C++ rule)",
    "shield_relative": "DESPOT's shield blocks a move within D_far of a hand only if it ends "
                       "nearer the hand than braking would (off: nearer than the arm is now)",
    "shield_band_escape": "with the relative shield, an arm just outside D_hum may back away "
                          "from a hand (off: it stands)",
    "commit_heading": "DESPOT's leaf value first finishes the can the arm heads for, then goes "
                      "nearest-first (off: nearest-first from the leaf)",
    "shield_stopping": "DESPOT's shield also brakes a move from whose new speed the brake would "
                       "pass within D_hum (+ stopping_margin) of a hand",
    "stopping_margin": "metres added to D_hum in the stopping test of shield_stopping (the "
                       "world's arm stops a little later than the model's)",
}


def rule_type(name: str) -> type:
    """bool or float: the type of a rule's value."""
    return type(getattr(DecisionRules, name))
