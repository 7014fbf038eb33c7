"""Every node declares its parameters from one specification: `ros2 param describe` gives a
description and a range, choices or constraint for each; `ros2 param set` is refused (the
parameters are read-only); a wrong type is the same clear error and exit code 2 in every node."""
from __future__ import annotations

import pytest
from rcl_interfaces.msg import Parameter, ParameterValue
from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters

NODES = {   # name: (package, executable, a float parameter of it)
    "world": ("hrc_sim", "world", "dt"),
    "human": ("hrc_sim", "human", "speed"),
    "belief_tracker": ("hrc_belief", "belief_tracker", "decay_tau_s"),
    "planner": ("hrc_planner", "planner", "time_budget_s"),
    "record": ("hrc_bag", "record", "flush_period_s"),
}


def call(g, srv_type, name, request, timeout=30.0, attempts=3):
    """A service call; asked again when no answer comes (a request sent right after the
    service was discovered can be lost on the way, seen once in a suite run)."""
    client = g.node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=timeout), f"no service {name}"
    for _ in range(attempts):
        future = client.call_async(request)
        if g.wait_until(future.done, timeout / attempts):
            return future.result()
    raise AssertionError(f"{name} did not answer {attempts} requests in {timeout} s")


@pytest.mark.parametrize("node", sorted(NODES))
def test_parameters_are_described_and_read_only(ros_graph, tmp_path, node):
    g = ros_graph
    pkg, exe, _ = NODES[node]
    extra = ["-p", f"output:={tmp_path / 'bag'}"] if node == "record" else []
    g.start(node, [g.exe(pkg, exe), "--ros-args", *extra])
    names = call(g, ListParameters, f"/{node}/list_parameters", ListParameters.Request()).result.names
    names = [n for n in names if n != "use_sim_time"]
    assert len(names) > 5
    desc = call(g, DescribeParameters, f"/{node}/describe_parameters",
                DescribeParameters.Request(names=names)).descriptors
    for d in desc:
        assert d.description, f"{node}: {d.name} has no description"
        assert d.read_only, f"{node}: {d.name} is not read-only"
        bounded = d.floating_point_range or d.integer_range or d.additional_constraints
        typ = d.type
        assert bounded or typ == 1, f"{node}: {d.name} has no range, choices or constraint"  # 1: bool
    first = names[0]
    res = call(g, SetParameters, f"/{node}/set_parameters", SetParameters.Request(parameters=[
        Parameter(name=first, value=ParameterValue(type=4, string_value="x"))])).results
    assert not res[0].successful


@pytest.mark.parametrize("node", sorted(NODES))
def test_a_wrong_type_is_one_clear_error_in_every_node(ros_graph, node):
    g = ros_graph
    pkg, exe, name = NODES[node]
    p = g.start(node, [g.exe(pkg, exe), "--ros-args", "-p", f"{name}:=abc"])
    assert g.wait_until(lambda: not p.alive(), 60)
    assert p.popen.returncode == 2
    assert f"[{node}] error: parameter {name}: expected float, got 'abc'" in p.output()


def test_the_planners_model_of_the_safety_layer_has_the_worlds_values():
    """config/planner.yaml's model_safety_* are the world's monitor as config/world.yaml ships it."""
    from hrc_planner.config import PlannerConfig
    from hrc_sim.config import node_defaults
    p, w = PlannerConfig.shipped(), node_defaults("world")
    assert p.model_safety_human_speed == w["safety_human_speed"]
    assert p.model_safety_reaction_time == w["safety_reaction_time"]
    assert p.model_safety_margin == pytest.approx(
        w["safety_intrusion"] + w["safety_human_uncertainty"] + w["safety_robot_uncertainty"])


def test_the_planners_model_of_the_person_s_reaction_is_the_typical_persons():
    """config/planner.yaml's model_human_* reaction values are hrc_sim's typical preset's, and
    the model's hands react exactly when the default person does."""
    from hrc_planner.config import PlannerConfig
    from hrc_sim.config import node_defaults
    from hrc_sim.reaction import reaction_params
    p = PlannerConfig.shipped()
    r = reaction_params("typical")
    assert p.model_human_reaction == reaction_params(node_defaults("human")["reaction"]).enabled
    assert p.model_human_slow_distance_m == r.slow_distance_m
    assert p.model_human_stop_distance_m == r.stop_distance_m
    assert p.model_human_min_speed_factor == r.min_speed_factor
    assert p.model_human_target_clear_m == r.target_clear_m
