"""One way to specify, declare, check and document a node's ROS parameters.

Each node lists its parameters once as `Param`s (name, type, description, and a range, the
choices, or a note on what a free string may be); the shipped values live in the package's
`config/<node>.yaml` (`/**: ros__parameters:`), so `--params-file` takes the same file.
`declare` declares every parameter read-only with a descriptor that `ros2 param describe`
shows, coerces the value (an int for a float is fine), checks its range or choices, and
raises `UsageError` with the parameter's name on anything else: one message and exit code 2
in every node. `help_text` renders `--help` from the same table. The shape follows
generate_parameter_library (types, descriptions, validation per parameter). No rclpy at
module level: `--help` runs without ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from hrc_common.node_runner import UsageError


@dataclass(frozen=True)
class Param:
    """One parameter: `type` is bool, int, float, str or list (of strings)."""
    name: str
    type: type
    description: str
    range: tuple | None = None        # (low, high), inclusive, for int and float
    choices: tuple | None = None      # the values a str may take
    constraint: str = ""              # what a free str or list may be, for `describe`
    read_only: bool = True            # set at start only (`ros2 param set` is refused)

    def constraint_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(str(c) for c in self.choices)
        if self.range is not None:
            return f"in [{self.range[0]:g}, {self.range[1]:g}]"
        return self.constraint

    def coerce(self, value: Any) -> Any:
        """`value` as this parameter's type and within its constraints, or UsageError."""
        try:
            v = _as_type(self.type, value)
        except (TypeError, ValueError):
            raise UsageError(f"parameter {self.name}: expected {self.type.__name__}, got "
                             f"{value!r}") from None
        if self.choices is not None and v not in self.choices:
            raise UsageError(f"parameter {self.name}={v!r}: choose one of "
                             f"{', '.join(str(c) for c in self.choices)}")
        if self.range is not None and not (self.range[0] <= v <= self.range[1]):
            raise UsageError(f"parameter {self.name}={v!r} outside [{self.range[0]:g}, "
                             f"{self.range[1]:g}]")
        return v


def _as_type(t: type, v: Any) -> Any:
    if t is bool:
        if isinstance(v, str):
            if v.lower() in ("true", "1", "yes"):
                return True
            if v.lower() in ("false", "0", "no"):
                return False
            raise ValueError(v)
        if isinstance(v, (bool, int)) and v in (0, 1):
            return bool(v)
        raise ValueError(v)
    if t is int:
        if isinstance(v, bool) or (isinstance(v, float) and not v.is_integer()):
            raise ValueError(v)
        if isinstance(v, str):
            return int(v.strip())
        return int(v)
    if t is float:
        if isinstance(v, bool):
            raise ValueError(v)
        out = float(v)
        if math.isnan(out):
            raise ValueError(v)
        return out
    if t is list:
        if isinstance(v, str):
            text = v.strip().strip("[]")
            return [s.strip().strip("'\"") for s in text.split(",") if s.strip().strip("'\"")]
        if isinstance(v, (list, tuple)):
            return [str(x) for x in v]
        raise ValueError(v)
    if t is str:
        if isinstance(v, (list, tuple, dict)):
            raise ValueError(v)
        return str(v)
    raise TypeError(f"unsupported parameter type {t!r}")


def config_path(package: str, node: str, source_file: str) -> Path:
    """config/<node>.yaml: the installed share directory first, then the source tree of the
    package whose module is `source_file` (config/ beside the Python package)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        p = Path(get_package_share_directory(package)) / "config" / f"{node}.yaml"
        if p.exists():
            return p
    except Exception:  # noqa: BLE001 - not installed or no ament index: the source tree
        pass
    return Path(source_file).resolve().parents[1] / "config" / f"{node}.yaml"


def load_defaults(path: Path, spec: Sequence[Param]) -> dict[str, Any]:
    """The shipped values of `spec` from a parameters file; every parameter must be there,
    and nothing else."""
    data = yaml.safe_load(Path(path).read_text()) or {}
    values = (data.get("/**") or {}).get("ros__parameters") or {}
    names = [p.name for p in spec]
    missing = [n for n in names if n not in values]
    unknown = [n for n in values if n not in names]
    if missing or unknown:
        raise RuntimeError(f"{path}: " + "; ".join(
            x for x in (f"lacks {missing}" if missing else "",
                        f"sets unknown parameters {unknown}" if unknown else "") if x))
    return {p.name: p.coerce(values[p.name]) for p in spec}


def check(spec: Sequence[Param], values: Mapping[str, Any]) -> dict[str, Any]:
    """Every value of `values` coerced and checked against its Param (UsageError)."""
    by_name = {p.name: p for p in spec}
    unknown = [k for k in values if k not in by_name]
    if unknown:
        raise UsageError(f"unknown parameters {unknown}")
    return {k: by_name[k].coerce(v) for k, v in values.items()}


def declare(node, spec: Sequence[Param], defaults: Mapping[str, Any]) -> dict[str, Any]:
    """Declare every parameter on `node` with a descriptor (description, range or choices,
    read-only); returns the values in effect, coerced and checked."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    out = {}
    for p in spec:
        d = ParameterDescriptor(description=p.description, read_only=p.read_only,
                                additional_constraints=p.constraint_text(),
                                dynamic_typing=True)   # `-p x:=1` for a float: coerced below
        if p.range is not None and p.type is float:
            d.floating_point_range = [FloatingPointRange(from_value=float(p.range[0]),
                                                         to_value=float(p.range[1]))]
        elif p.range is not None and p.type is int:
            d.integer_range = [IntegerRange(from_value=int(p.range[0]), to_value=int(p.range[1]),
                                            step=1)]
        default = defaults[p.name]
        try:
            node.declare_parameter(p.name, list(default) if p.type is list else default, d)
        except Exception as err:  # noqa: BLE001 - rclpy's own check of an override
            raise UsageError(f"parameter {p.name}: {err}") from None
        out[p.name] = p.coerce(node.get_parameter(p.name).value)
    return out


def help_requested(argv: Sequence[str]) -> bool:
    """-h or --help before any --ros-args."""
    argv = list(argv)
    head = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    return any(a in ("-h", "--help") for a in head[1:])


def help_text(package: str, node: str, summary: str, spec: Sequence[Param],
              defaults: Mapping[str, Any], source: Path | str, topics: str = "",
              usage_args: str = "") -> str:
    """`--help`: usage, what the node does, its topics and every parameter."""
    lines = [f"usage: ros2 run {package} {node} {usage_args}[--ros-args -p NAME:=VALUE ... "
             f"| --params-file FILE]", "", summary.strip(), ""]
    if topics:
        lines += [topics.strip(), ""]
    lines.append(f"parameters (defaults from {source}; all read-only once the node runs):")
    for p in spec:
        c = p.constraint_text()
        lines.append(f"  {p.name} ({p.type.__name__}, default {defaults[p.name]!r}"
                     f"{'; ' + c if c else ''})\n      {p.description}")
    return "\n".join(lines)


_TYPES = {"bool": bool, "int": int, "float": float, "str": str, "list": list}


def spec_path(package: str, node: str, source_file: str) -> Path:
    """config/<node>.spec.yaml: the parameters' types, descriptions and validation."""
    return config_path(package, f"{node}.spec", source_file)


def load_spec(path: Path) -> list[Param]:
    """The Params of a spec file: one entry per parameter, in order, each a mapping with
    `type` (bool, int, float, str, list), `description`, and optionally `range` [low, high],
    `choices` [...], `constraint` (text) and `read_only` (default true)."""
    data = yaml.safe_load(Path(path).read_text()) or {}
    out = []
    for name, entry in data.items():
        try:
            t = _TYPES[entry["type"]]
        except KeyError:
            raise RuntimeError(f"{path}: parameter {name}: type must be one of {sorted(_TYPES)}") from None
        rng = entry.get("range")
        out.append(Param(name, t, str(entry["description"]),
                         range=tuple(t(x) for x in rng) if rng is not None else None,
                         choices=tuple(entry["choices"]) if "choices" in entry else None,
                         constraint=str(entry.get("constraint", "")),
                         read_only=bool(entry.get("read_only", True))))
    return out


def node_help(package: str, node: str, doc: str, spec: Sequence[Param], source_file: str,
              topics: str = "", usage_args: str = ""):
    """A callable that renders a node's --help (its docstring's first paragraph, its topics,
    every parameter with its shipped value from config/<node>.yaml)."""
    def render() -> str:
        path = config_path(package, node, source_file)
        return help_text(package, node, doc.split("\n\n")[0], spec, load_defaults(path, spec), path,
                         topics, usage_args)
    return render
