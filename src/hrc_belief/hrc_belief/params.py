"""The belief_tracker's parameters: one specification here, the shipped values in
config/belief_tracker.yaml (hrc_common.params). Pure (no rclpy), so `--help` and the
headless runner read them without ROS."""
from __future__ import annotations

from pathlib import Path

from hrc_common.params import config_path as _config_path
from hrc_common.params import help_text, load_spec, spec_path
from hrc_common.params import load_defaults as _load_defaults

PACKAGE = "hrc_belief"
NODE = "belief_tracker"
SPEC = load_spec(spec_path(PACKAGE, NODE, __file__))   # config/{NODE}.spec.yaml


def config_path() -> Path:
    """The installed config (share/hrc_belief/config) or, from a source tree, the package's."""
    return _config_path(PACKAGE, NODE, __file__)


def load_defaults(path: Path | None = None) -> dict:
    return _load_defaults(path or config_path(), SPEC)


def usage() -> str:
    summary = ("Infers which can each human reaches for (MaxEnt inverse optimal control on the "
               "hand\ntrajectory), one estimator per human.")
    topics = ("topics:\n  subscribes /<id>/hand (geometry_msgs/PointStamped, best effort), /scene "
              "(hrc_msgs/Scene, transient local)\n  publishes  /<id>/goal_belief (hrc_msgs/GoalBelief) "
              "per accepted hand point, decaying stale\n             beliefs on a timer, a MarkerArray "
              "on the marker topic, /diagnostics, /hrc/ready")
    return help_text(PACKAGE, NODE, summary, SPEC, load_defaults(), config_path(), topics)


def inference_params(values: dict | None = None):
    """The estimator's InferenceParams from belief_tracker parameter values (default: the
    shipped ones), as the node builds them: the headless runner uses the same."""
    from .goal_inference import InferenceParams, parse_hypothesis
    v = load_defaults() if values is None else values
    return InferenceParams(
        hypotheses=tuple(parse_hypothesis(h) for h in v["hypotheses"]),
        hypothesis_memory=float(v["hypothesis_memory"]), score_gain=float(v["score_gain"]),
        direction_window_s=float(v["direction_window_s"]), rest_speed=float(v["rest_speed"]),
        rest_time_s=float(v["rest_time_s"]), turn_cos=float(v["turn_cos"]),
        min_reach_m=float(v["min_reach_m"]), grasp_radius_m=float(v["grasp_radius_m"]),
        stale_timeout_s=float(v["stale_timeout_s"]), decay_tau_s=float(v["decay_tau_s"]))
