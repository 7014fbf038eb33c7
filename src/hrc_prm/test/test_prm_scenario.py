"""Scenario loading and validation."""

import copy
import math

import numpy as np
import pytest
import yaml

from hrc_prm.scenario import (REACH_MAX, ScenarioError, can_grasp_point, list_scenarios,
                              load_scenario, scenario_digest, scenario_from_dict,
                              scenario_path)


@pytest.fixture(scope="module")
def raw_default():
    return yaml.safe_load(scenario_path("default").read_text())


def test_shipped_scenarios_load():
    assert set(list_scenarios()) >= {"default", "cans12", "cans24", "two_humans"}
    counts = {n: len(load_scenario(n).cans) for n in ("default", "cans12", "cans24")}
    assert counts == {"default": 6, "cans12": 12, "cans24": 24}
    assert len(load_scenario("two_humans").humans) == 2
    s = load_scenario("default")
    assert s.name == "default" and s.source.endswith("default.yaml")
    assert s.can_ids == tuple(f"can_{i}" for i in range(6))
    for c in s.cans:
        assert c.position.shape == (3,)
        assert c.position[2] == pytest.approx(s.table.top_z)


def test_load_by_path_matches_name(tmp_path, raw_default):
    p = tmp_path / "copy.yaml"
    p.write_text(yaml.safe_dump(raw_default))
    a, b = load_scenario("default"), load_scenario(str(p))
    assert scenario_digest(a) == scenario_digest(b)
    assert b.source == str(p)


def test_digest_changes_with_content(raw_default):
    base = scenario_digest(scenario_from_dict(raw_default))
    d = copy.deepcopy(raw_default)
    d["cans"][0]["position"] = [0.41, -0.25]
    assert scenario_digest(scenario_from_dict(d)) != base
    d = copy.deepcopy(raw_default)
    d["description"] = "other words"
    assert scenario_digest(scenario_from_dict(d)) == base


def test_grasp_point_is_top_centre():
    c = load_scenario("default").can("can_4")
    g = can_grasp_point(c)
    np.testing.assert_allclose(g, c.position + [0, 0, c.height])


def test_unknown_name_and_can_id():
    with pytest.raises(ScenarioError, match="unknown name"):
        load_scenario("no_such_scenario")
    with pytest.raises(ScenarioError, match="can id 'can_99'"):
        load_scenario("default").can("can_99")
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario("/nonexistent/x.yaml")


def _bad(raw, edit):
    d = copy.deepcopy(raw)
    edit(d)
    return d


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["cans"][2].__setitem__("position", [float("nan"), 0.0]), r"cans\[2\]\.position\[0\]"),
    (lambda d: d["cans"][1].__setitem__("radius", -0.01), r"cans\[1\]\.radius"),
    (lambda d: d["cans"][3].__setitem__("id", "can_0"), r"cans\[3\]\.id: duplicate"),
    (lambda d: d["cans"][1].__setitem__("id", "3bad id"), r"cans\[1\]\.id"),
    (lambda d: d["cans"][1].__setitem__("position", [0.42, -0.24]), r"cans\[1\]\.position: .*overlaps"),
    (lambda d: d["cans"][0].__setitem__("position", [REACH_MAX + 0.1, 0.0]), r"cans\[0\]\.position: .*out of reach"),
    (lambda d: d["cans"][0].__setitem__("position", [0.4, 0.0, 0.9]), r"cans\[0\]\.position: .*table top"),
    (lambda d: d["cans"][0].__setitem__("colour", "red"), r"cans\[0\]\.colour: unknown field"),
    (lambda d: d["cans"][0].pop("height"), r"cans\[0\]\.height: missing"),
    (lambda d: d["table"].__setitem__("size", [1.2, 1.2]), r"table\.size"),
    (lambda d: d["distances"].__setitem__("d_g", float("inf")), r"distances\.d_g"),
    (lambda d: d["distances"].__setitem__("d_far", 0.1), r"distances\.d_far"),
    (lambda d: d["humans"][0].__setitem__("start", [0.5, 0.0, 0.9]), r"humans\[0\]\.start: .*inside the table"),
    (lambda d: d["robot_base"].__setitem__("position", [0.0, 0.0, 0.5]), r"robot_base\.position"),
    (lambda d: d.__setitem__("hand_radius", "big"), r"hand_radius"),
    (lambda d: d.__setitem__("extra", 1), r"scenario\.extra: unknown field"),
    (lambda d: d.__setitem__("cans", []), r"cans: expected a non-empty list"),
])
def test_bad_scenarios_name_the_field(raw_default, edit, field):
    with pytest.raises(ScenarioError, match="^" + field):
        scenario_from_dict(_bad(raw_default, edit))


def test_bad_yaml_file(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(str(p))


def test_geometry_of_shipped_scenarios():
    """The human's points lie outside the table on the far side; cans are within reach."""
    for n in list_scenarios():
        s = load_scenario(n)
        for h in s.humans:
            for p in (h.start, h.dropoff):
                assert p[0] > s.table.upper[0] or abs(p[1]) > s.table.upper[1]
        for c in s.cans:
            assert 0.3 <= math.hypot(*(c.position[:2] - s.robot_base[:2])) <= 0.75
