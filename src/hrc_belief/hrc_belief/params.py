"""The belief_tracker's parameters: defaults live in config/belief_tracker.yaml only.

Pure (no rclpy), so `--help` can print them without starting ROS.
"""
from __future__ import annotations

from pathlib import Path

import yaml

PACKAGE = "hrc_belief"
CONFIG_NAME = "belief_tracker.yaml"


def config_path() -> Path:
    """The installed config (share/hrc_belief/config) or, from a source tree, the package's."""
    try:
        from ament_index_python.packages import get_package_share_directory
        p = Path(get_package_share_directory(PACKAGE)) / "config" / CONFIG_NAME
        if p.is_file():
            return p
    except Exception:  # noqa: BLE001 - not installed / no ament index: use the source tree
        pass
    p = Path(__file__).resolve().parent.parent / "config" / CONFIG_NAME
    if not p.is_file():
        raise FileNotFoundError(f"{CONFIG_NAME} not found (looked in the ament index and {p})")
    return p


def load_defaults(path: Path | None = None) -> dict:
    data = yaml.safe_load((path or config_path()).read_text())
    try:
        return dict(data["/**"]["ros__parameters"])
    except (KeyError, TypeError) as e:
        raise ValueError(f"{path or config_path()}: expected '/**: ros__parameters:'") from e


def _comments(path: Path) -> dict:
    """Trailing comments of `name: value  # comment` lines, for --help."""
    out = {}
    for line in path.read_text().splitlines():
        s = line.strip()
        if ":" in s and not s.startswith("#") and "#" in s:
            name = s.split(":", 1)[0].strip()
            out[name] = s.split("#", 1)[1].strip()
    return out


def usage() -> str:
    path = config_path()
    defaults = load_defaults(path)
    notes = _comments(path)
    lines = [
        "usage: ros2 run hrc_belief belief_tracker [--help] [--ros-args -p NAME:=VALUE ...]",
        "",
        "Infers which can each human reaches for (MaxEnt inverse optimal control on the hand",
        "trajectory). Subscribes /<id>/hand (geometry_msgs/PointStamped) and /scene",
        "(hrc_msgs/Scene, transient local); publishes /<id>/goal_belief (hrc_msgs/GoalBelief)",
        "per accepted hand point, decaying stale beliefs on a timer, a MarkerArray on the",
        "marker topic and diagnostic_msgs/DiagnosticArray (counters) on /diagnostics.",
        "",
        f"parameters (defaults from {path}):",
    ]
    for name, value in defaults.items():
        note = f"  # {notes[name]}" if name in notes else ""
        lines.append(f"  {name} = {value!r}{note}")
    return "\n".join(lines)


def inference_params(values: dict | None = None):
    """The estimator's InferenceParams from belief_tracker parameter values (default: the
    shipped ones), as the node builds them: the headless runner uses the same."""
    from .goal_inference import InferenceParams
    v = load_defaults() if values is None else values
    return InferenceParams(
        beta=float(v["beta"]), rest_speed=float(v["rest_speed"]),
        rest_time_s=float(v["rest_time_s"]), turn_cos=float(v["turn_cos"]),
        min_reach_m=float(v["min_reach_m"]), grasp_radius_m=float(v["grasp_radius_m"]),
        stale_timeout_s=float(v["stale_timeout_s"]), decay_tau_s=float(v["decay_tau_s"]),
        adapt_to_noise=bool(v["adapt_to_noise"]), noise_ref=float(v["noise_ref"]),
        noise_gain=float(v["noise_gain"]))
