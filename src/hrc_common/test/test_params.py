"""One parameter specification for every node: coercion, validation, spec files, --help."""
import glob
from pathlib import Path

import numpy as np
import pytest

from hrc_common.checks import stamp_reason, workspace_box
from hrc_common.node_runner import UsageError
from hrc_common.params import Param, check, help_text, load_defaults, load_spec

SRC = Path(__file__).resolve().parents[2]


def test_values_are_coerced_to_their_type_and_checked():
    dt = Param("dt", float, "step", range=(1e-4, 1.0))
    assert dt.coerce(1) == 1.0 and isinstance(dt.coerce(1), float)   # an int for a float is fine
    for bad in ("abc", True, float("nan")):
        with pytest.raises(UsageError, match="parameter dt: expected float"):
            dt.coerce(bad)
    with pytest.raises(UsageError, match=r"dt=2.0 outside \[0.0001, 1\]"):
        dt.coerce(2)
    n = Param("n", int, "count", range=(0, 10))
    assert n.coerce(3.0) == 3 and n.coerce("4") == 4
    with pytest.raises(UsageError):
        n.coerce(2.5)
    flag = Param("on", bool, "switch")
    assert flag.coerce("true") is True and flag.coerce(0) is False
    with pytest.raises(UsageError):
        flag.coerce("maybe")
    mode = Param("mode", str, "mode", choices=("a", "b"))
    with pytest.raises(UsageError, match="choose one of a, b"):
        mode.coerce("c")
    ids = Param("ids", list, "ids")
    assert ids.coerce("x, y") == ["x", "y"] and ids.coerce(["x"]) == ["x"] and ids.coerce("") == []


def test_every_node_spec_matches_its_shipped_values_and_has_a_constraint():
    specs = sorted(glob.glob(str(SRC / "*" / "config" / "*.spec.yaml")))
    assert len(specs) == 6      # world, human, belief_tracker, planner, record, play
    for path in specs:
        spec = load_spec(Path(path))
        values = load_defaults(Path(path.replace(".spec.yaml", ".yaml")), spec)
        assert set(values) == {p.name for p in spec}
        for p in spec:
            assert p.description, (path, p.name)
            assert p.type is bool or p.constraint_text(), (path, p.name)


def test_unknown_or_missing_parameters_are_refused(tmp_path):
    spec = [Param("a", float, "x", range=(0.0, 1.0)), Param("b", str, "y", constraint="text")]
    with pytest.raises(UsageError, match="unknown parameters"):
        check(spec, {"c": 1})
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    a: 0.5\n    z: 1\n")
    with pytest.raises(RuntimeError, match=r"lacks \['b'\]; sets unknown parameters \['z'\]"):
        load_defaults(f, spec)
    text = help_text("pkg", "node", "What it does.", spec, {"a": 0.5, "b": "t"}, f)
    assert "a (float, default 0.5; in [0, 1])" in text and "b (str, default 't'; text)" in text


def test_stamps_and_the_workspace_box():
    assert stamp_reason(10.0, 10.0, 1.0, 0.5) is None
    assert stamp_reason(8.0, 10.0, 1.0, 0.5) == "stale_stamp"
    assert stamp_reason(11.0, 10.0, 1.0, 0.5) == "future_stamp"
    assert stamp_reason(9.9, 10.0, 1.0, 0.5, last=9.9) == "out_of_order"
    assert stamp_reason(float("nan"), 10.0, 1.0, 0.5) == "non_finite"
    lo, hi = workspace_box((1.0, 0.0, 0.7), (1.0, 2.0, 0.04), 0.5, 1.5)
    assert np.allclose(lo, [0.0, -1.5, 0.18]) and np.allclose(hi, [2.0, 1.5, 2.22])
    lo, hi = workspace_box((1.0, 0.0, 0.7), (1.0, 2.0, 0.04), 0.5, 1.5, floor=0.0,
                           points=[(3.0, 0.0, 1.0)])
    assert lo[2] == 0.0 and hi[0] == pytest.approx(3.1)
