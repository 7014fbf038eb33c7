"""The world node's input rules as pure functions: each bad value is rejected with its field."""
import math

import numpy as np
import pytest

from hrc_prm.scenario import load_scenario
from hrc_sim.inputs import (StampChecker, StampRules, check_duration, check_hand,
                            check_point_derivatives, workspace_box)

LIM = np.full(6, math.pi)


def test_stamps_future_stale_duplicate_and_out_of_order_are_rejected():
    c = StampChecker(StampRules(max_future_s=0.1, max_age_s=0.5))
    now = 1000.0
    assert c.check(now - 0.01, now) is None
    assert c.check(now + 0.5, now).detail.endswith("in the future")
    assert "stale" in c.check(now - 0.8, now).detail
    assert "duplicate" in c.check(now - 0.01, now).detail
    assert "out of order" in c.check(now - 0.02, now).detail
    assert c.check(now, now) is None            # later than the last accepted: fine
    assert c.check(0.0, now) is None            # unstamped: accepted, no order
    assert c.check(0.0, now) is None
    assert c.check(math.nan, now).field == "header.stamp"
    assert c.check(now + 0.05, now) is None     # within the future tolerance


def test_durations_and_point_derivatives():
    assert check_duration(0, 0, 500_000_000) is None
    assert check_duration(2, 0, 1_000_000_000).field == "points[2].time_from_start"
    assert check_duration(1, -1, 0).field == "points[1].time_from_start"
    assert check_point_derivatives(0, 6, [], [], LIM) is None
    assert check_point_derivatives(0, 6, [0.1] * 6, [0.0] * 6, LIM) is None
    assert check_point_derivatives(0, 6, [0.1] * 3, [], LIM).field == "points[0].velocities"
    assert check_point_derivatives(1, 6, [math.nan] + [0] * 5, [], LIM).field == "points[1].velocities"
    assert check_point_derivatives(0, 6, [], [math.inf] * 6, LIM).field == "points[0].accelerations"
    over = check_point_derivatives(0, 6, [0, 0, 4.0, 0, 0, 0], [], LIM)
    assert over.field == "points[0].velocities" and "joint 2" in over.detail


def test_hand_frame_finiteness_and_workspace():
    s = load_scenario("default")
    box = workspace_box(s, 0.5)
    for h in s.humans:
        assert check_hand(h.start, "world", box) is None
        assert check_hand(h.dropoff, "", box) is None
    assert check_hand((0.5, 0.0, 1.0), "camera", box).field == "frame_id"
    assert check_hand((math.nan, 0.0, 1.0), "world", box).field == "point"
    assert check_hand((0.5, 0.0, 9.0), "world", box).field == "workspace"
    assert check_hand((0.5, -3.0, 1.0), "world", box).field == "workspace"
    assert check_hand((0.5, 0.0, -0.1), "world", box).field == "workspace"
