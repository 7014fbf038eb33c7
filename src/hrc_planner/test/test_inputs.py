"""hrc_planner.inputs: the planner node's input checks and watchdogs, without DDS."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hrc_planner import inputs as I

JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
          "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
LO, HI = np.full(6, -2 * math.pi), np.full(6, 2 * math.pi)
Q = [0.0, -1.9, 1.9, -1.57, -1.57, 0.0]
NOW = 1000.0


def joint(names=JOINTS, pos=Q, vel=(0.0,) * 6, stamp=NOW, last=None):
    return I.check_joint_state(names, pos, vel, stamp, NOW, JOINTS, LO, HI, last)


def test_a_good_joint_state_is_reordered_to_the_robot_order():
    names = list(reversed(JOINTS)) + ["gripper"]
    pos = list(reversed(Q)) + [0.5]
    vel = list(reversed([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])) + [0.0]
    r = joint(names, pos, vel)
    assert r.reason is None
    np.testing.assert_allclose(r.q, Q)
    np.testing.assert_allclose(r.qdot, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    assert joint(vel=()).qdot is None          # no velocities: allowed, unknown


@pytest.mark.parametrize("kw,reason", [
    (dict(names=JOINTS[:5], pos=Q[:5], vel=()), "joint_names"),
    (dict(names=JOINTS[:5] + ["shoulder_pan_joint"]), "joint_names"),
    (dict(pos=Q[:5]), "length"),
    (dict(vel=(0.0,) * 3), "length"),
    (dict(pos=[math.nan] + Q[1:]), "non_finite"),
    (dict(vel=[0, 0, math.inf, 0, 0, 0]), "non_finite"),
    (dict(pos=[7.0] + Q[1:]), "outside_limits"),
    (dict(stamp=NOW + 5.0), "future_stamp"),
    (dict(stamp=NOW - 5.0), "stale_stamp"),
    (dict(stamp=0.0), "stale_stamp"),
    (dict(stamp=NOW - 0.1, last=NOW - 0.05), "out_of_order"),
    (dict(stamp=NOW - 0.1, last=NOW - 0.1), "out_of_order"),     # duplicate
])
def test_bad_joint_states_are_rejected_with_a_reason(kw, reason):
    assert joint(**kw).reason == reason


BOX = I.workspace_box((0.55, 0.0, 0.36), (0.8, 1.2, 0.72), 1.0, 1.5)


def test_workspace_box_is_the_table_grown_by_the_margin():
    lo, hi = BOX
    np.testing.assert_allclose(lo, [0.15 - 1.0, -0.6 - 1.0, -1.0])
    np.testing.assert_allclose(hi, [0.95 + 1.0, 0.6 + 1.0, 0.72 + 1.5])


@pytest.mark.parametrize("point,frame,stamp,last,reason", [
    ((1.0, 0.0, 0.9), "world", NOW, None, None),
    ((1.0, 0.0, 0.9), "", NOW, NOW - 0.02, None),
    ((math.nan, 0.0, 0.9), "world", NOW, None, "non_finite"),
    ((1.0, -math.inf, 0.9), "world", NOW, None, "non_finite"),
    ((1.0, 0.0, 0.9), "map", NOW, None, "wrong_frame"),
    ((1.0, 0.0, 0.9), "world", NOW + 10, None, "future_stamp"),
    ((1.0, 0.0, 0.9), "world", NOW - 10, None, "stale_stamp"),
    ((1.0, 0.0, 0.9), "world", NOW - 0.1, NOW - 0.05, "out_of_order"),
    ((1.0, 0.0, 0.9), "world", NOW - 0.1, NOW - 0.1, "out_of_order"),
    ((40.0, 0.0, 0.9), "world", NOW, None, "outside_workspace"),
    ((1.0, 0.0, 5.0), "world", NOW, None, "outside_workspace"),
    ((1e308, 0.0, 0.9), "world", NOW, None, "outside_workspace"),
])
def test_hand_points(point, frame, stamp, last, reason):
    assert I.check_hand(point, frame, stamp, NOW, BOX, last)[0] == reason


GOALS = {"can_0": 0, "can_1": 1, "can_2": 2}


def test_a_good_belief_maps_onto_the_planner_goal_order():
    r, _, b = I.check_belief(["can_2", "can_0"], [0.25, 0.75], GOALS, "human", "human",
                             NOW, NOW)
    assert r is None
    np.testing.assert_allclose(b, [0.75, 0.0, 0.25])
    r, _, b = I.check_belief([], [], GOALS)      # no goal left
    assert r is None and not b.any()


@pytest.mark.parametrize("ids,probs,kw,reason", [
    (["can_0", "can_1"], [1.0], {}, "length"),
    (["can_0", "can_9"], [0.5, 0.5], {}, "unknown_id"),
    (["can_0", "can_0"], [0.5, 0.5], {}, "duplicate_id"),
    (["can_0", "can_1"], [math.nan, 1.0], {}, "non_finite"),
    (["can_0", "can_1"], [1.5, -0.5], {}, "negative"),
    (["can_0", "can_1"], [0.5, 0.4], {}, "not_normalised"),
    (["can_0", "can_1"], [5.0, 5.0], {}, "not_normalised"),
    (["can_0"], [1.0], dict(human_id="human_2", expected_human="human"), "human_id"),
    (["can_0"], [1.0], dict(stamp=NOW + 10, now=NOW), "future_stamp"),
    (["can_0"], [1.0], dict(stamp=NOW - 10, now=NOW), "stale_stamp"),
])
def test_bad_beliefs_are_rejected(ids, probs, kw, reason):
    r, detail, b = I.check_belief(ids, probs, GOALS, **kw)
    assert r == reason and b is None and detail


CANS = {"can_0": np.array([0.4, -0.2, 0.72]), "can_1": np.array([0.4, 0.2, 0.72])}


def obj(cid, pos=None, radius=0.03, height=0.12):
    return I.SceneObjectIn(cid, tuple(CANS.get(cid, np.zeros(3)) if pos is None else pos),
                           radius, height)


def test_scenes():
    r, _, ids = I.check_scene([obj("can_1")], CANS, "default", "default", "world")
    assert r is None and ids == {"can_1"}
    assert I.check_scene([], CANS)[2] == set()
    bad = [
        ([obj("can_1"), obj("can_1")], {}, "duplicate_id"),
        ([obj("can_7")], {}, "unknown_id"),
        ([obj("can_0", (math.nan, 0, 0))], {}, "non_finite"),
        ([obj("can_0", height=math.inf)], {}, "non_finite"),
        ([obj("can_0", (0.9, 0.0, 0.72))], {}, "position_mismatch"),
        ([obj("can_0")], dict(scenario="cans12", expected_scenario="default"), "scenario"),
        ([obj("can_0")], dict(frame_id="map"), "wrong_frame"),
    ]
    for objects, kw, reason in bad:
        r, detail, ids = I.check_scene(objects, CANS, **kw)
        assert (r, ids) == (reason, None), (objects, kw)


def test_rejections_count_every_one_and_log_throttled():
    t = [0.0]
    lines = []
    rej = I.Rejections(lines.append, period=2.0, clock=lambda: t[0])
    for k in range(5):
        t[0] = 0.5 * k
        rej.reject("hand", "non_finite", "NaN")
    rej.reject("scene", "unknown_id", "can_9")
    rej.fire("belief.human", "stale")
    v = rej.values()
    assert v["rejected.hand.non_finite"] == 5 and v["rejected.scene.unknown_id"] == 1
    assert v["rejected_total"] == 6 and v["watchdog_total"] == 1 and v["watchdog.belief.human"] == 1
    # the hand lines at t = 0 and t = 2.0 only; one each for the scene and the watchdog
    assert [ln for ln in lines if "hand" in ln] == [
        "rejected hand: NaN [rejected.hand.non_finite: 1 so far]",
        "rejected hand: NaN [rejected.hand.non_finite: 5 so far]"]
    assert len(lines) == 4


def test_watchdog_fires_on_the_fresh_to_stale_edge_only():
    d = I.Watchdog("belief", 0.15)
    assert d.update(0.0) is None and d.stale            # never fed: stale, no firing
    d.feed(1.0)
    assert d.update(1.1) == "recovered" and not d.stale
    assert d.update(1.15) is None
    assert d.update(1.16) == "fired" and d.stale and d.fired == 1
    assert d.update(1.5) is None and d.fired == 1        # one firing per outage
    d.feed(2.0)
    assert d.update(2.01) == "recovered"
    assert d.update(2.2) == "fired" and d.fired == 2
    off = I.Watchdog("x", 0.0)                           # timeout 0: off
    assert off.update(1e9) == "recovered" and not off.is_stale(1e9)
