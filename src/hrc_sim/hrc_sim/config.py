"""The world's and the human's settings from their node configuration, for nodes and runner.

config/world.yaml and config/human.yaml hold the shipped values. The world and human nodes
turn their declared parameters into the cores' parameter objects with these functions, and
the headless runner does the same from the same files (plus its overrides), so a headless
episode runs the world and the person that the live graph runs. No rclpy.
"""
from __future__ import annotations

import functools
from typing import Any, Mapping

from hrc_common.node_runner import UsageError
from hrc_common.params import check, config_path, load_defaults, load_spec, spec_path
from hrc_sim.human import HumanParams
from hrc_sim.reaction import ReactionParams, reaction_params as _preset
from hrc_sim.retreat import RetreatParams
from hrc_sim.safety import SafetyParams
from hrc_sim.world import WorldParams


@functools.lru_cache(maxsize=None)
def _spec(node: str) -> tuple:
    """The `world` or `human` node's parameter specification (read once per process)."""
    return tuple(load_spec(spec_path("hrc_sim", node, __file__)))


@functools.lru_cache(maxsize=None)
def _defaults(node: str) -> tuple:
    return tuple(load_defaults(config_path("hrc_sim", node, __file__), _spec(node)).items())


def node_defaults(node: str) -> dict[str, Any]:
    """The shipped parameter values of the `world` or `human` node, typed by its spec."""
    return dict(_defaults(node))


def node_values(node: str, changes: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The shipped values with `changes`, each checked against the node's spec (an unknown
    name or a wrong type raises hrc_common.params.UsageError)."""
    try:
        checked = check(_spec(node), changes or {})
    except UsageError as err:
        raise UsageError(f"{node} node: {err}") from None
    return {**node_defaults(node), **checked}


def world_params(p: Mapping[str, Any]) -> WorldParams:
    """WorldParams from world-node parameter values (every key of config/world.yaml)."""
    return WorldParams(
        dt=float(p["dt"]), grasp_approach_radius=float(p["grasp_approach_radius"]),
        hand_grasp_dwell=float(p["hand_grasp_dwell"]), hand_grasp_still=float(p["hand_grasp_still"]),
        stop_on_reject=bool(p["stop_on_reject"]), command_timeout_s=float(p["command_timeout_s"]),
        safety=SafetyParams(
            enabled=bool(p["safety_enabled"]), human_speed=float(p["safety_human_speed"]),
            reaction_time=float(p["safety_reaction_time"]), intrusion=float(p["safety_intrusion"]),
            human_uncertainty=float(p["safety_human_uncertainty"]),
            robot_uncertainty=float(p["safety_robot_uncertainty"]),
            hysteresis=float(p["safety_hysteresis"]),
            stale_hand_after=float(p["safety_stale_hand_after_s"])),
        retreat=RetreatParams(
            enabled=bool(p["retreat_enabled"]), distance=float(p["retreat_distance"]),
            lead_time=float(p["retreat_lead_time"]), keep_out=float(p["retreat_keep_out"]),
            closing_speed=float(p["retreat_closing_speed"])))


def human_params(p: Mapping[str, Any], scenario) -> HumanParams:
    """HumanParams from human-node parameter values; the grasp distance is the scenario's."""
    return HumanParams(
        speed=float(p["speed"]), noise=float(p["noise"]), linger=float(p["linger"]),
        drop_pause=float(p["drop_pause"]), start_delay=float(p["start_delay"]),
        erratic_switch_prob=float(p["erratic_switch_prob"]), motion=str(p["motion"]),
        curvature=float(p["curvature"]), hesitate_prob=float(p["hesitate_prob"]),
        grasp_distance=float(scenario.distances.d_g))


REACTION_FIELDS = ("slow_distance_m", "stop_distance_m", "min_speed_factor", "target_clear_m",
                   "patience_s", "rechoose_prob", "claim_distance_m", "detour_gain")


def reaction_params(p: Mapping[str, Any]) -> ReactionParams:
    """ReactionParams from human-node parameter values: the `reaction` preset, with each
    reaction_<field> that is >= 0 in place of the preset's value (a bad combination raises
    UsageError)."""
    overrides = {f: float(p[f"reaction_{f}"]) for f in REACTION_FIELDS
                 if float(p.get(f"reaction_{f}", -1.0)) >= 0.0}
    try:
        return _preset(str(p.get("reaction", "oblivious")), **overrides)
    except ValueError as err:
        raise UsageError(f"human node: {err}") from None


def human_step_s(p: Mapping[str, Any]) -> float:
    """The human's fixed step: one hand point per step, rate_hz of them per second."""
    return 1.0 / float(p["rate_hz"])
