"""The readiness gate: the episode starts only when every awaited node has said ready."""
from hrc_common.ready import ReadyGate, parse_names


def test_names_parse_from_a_parameter_string_or_list():
    assert parse_names("human, belief_tracker,planner") == ["human", "belief_tracker", "planner"]
    assert parse_names("['human', 'planner']") == ["human", "planner"]
    assert parse_names(["human"]) == ["human"]
    assert parse_names("") == [] and parse_names("  ") == []


def test_the_gate_opens_when_every_awaited_node_is_ready_and_not_before():
    g = ReadyGate(["human", "planner"])
    assert not g.open and g.waiting() == ["human (not heard from)", "planner (not heard from)"]
    assert g.update("planner", False, "warming up")
    assert not g.open and "planner (warming up)" in g.waiting()
    assert g.update("human", True, "6 cans")
    assert not g.open and g.waiting() == ["planner (warming up)"]
    assert not g.update("recorder", True)      # not awaited: ignored
    assert not g.update("human", True, "6 cans")  # the same word again: no change
    assert g.update("planner", True, "model warm")
    assert g.open and g.waiting() == []
    g.update("planner", False, "stale hand")   # a node may take it back
    assert not g.open


def test_a_gate_that_awaits_nobody_is_open():
    assert ReadyGate([]).open
