"""hrc_belief.inputs: the belief tracker's scene checks and counters, without DDS."""
from __future__ import annotations

import math

from hrc_belief.inputs import Rejections, check_scene_objects, human_id_reason, table_ok


def test_good_objects_are_kept_in_order_with_their_goal_points():
    chk = check_scene_objects([("can_b", (0.4, 0.2, 0.72), 0.12), ("can_a", (0.4, -0.2, 0.72), 0.1)],
                              goal_height_fraction=0.5)
    assert chk.ids == ["can_b", "can_a"] and not chk.rejected
    assert chk.goals[0] == (0.4, 0.2, 0.72 + 0.06)


def test_each_bad_object_is_dropped_with_its_reason_and_the_rest_kept():
    objs = [("", (0, 0, 0), 0.1), ("a", (0.1, 0, 0.7), 0.1), ("a", (0.2, 0, 0.7), 0.1),
            ("b", (math.nan, 0, 0.7), 0.1), ("c", (0, 0, 0.7), math.inf),
            ("d", (1e3, 0, 0.7), 0.1), ("e", (0.3, 0.1, 0.7), 0.1)]
    chk = check_scene_objects(objs)
    assert chk.ids == ["a", "e"]
    assert [r for r, _ in chk.rejected] == ["empty_id", "duplicate_id", "non_finite", "non_finite",
                                            "outside_workspace"]


def test_table_and_human_ids():
    assert table_ok((0.55, 0, 0.36), (0.8, 1.2, 0.72))
    assert not table_ok((math.nan, 0, 0.36), (0.8, 1.2, 0.72))
    assert not table_ok((0.55, 0, 0.36), (0.8, -1.2, 0.72))
    assert not table_ok((0.55, 0, 0.36), (0.8, 1e9, 0.72))
    assert human_id_reason("human_2", 1) is None
    assert human_id_reason("bad/name", 1) == "bad_human_id"
    assert human_id_reason("", 1) == "bad_human_id"
    assert human_id_reason("h", 16) == "too_many_humans"


def test_rejections_count_and_throttle():
    t = [0.0]
    lines = []
    rej = Rejections(lines.append, period=1.0, clock=lambda: t[0])
    for k in range(4):
        t[0] = 0.4 * k          # 0, 0.4, 0.8, 1.2: logged at 0 and 1.2
        rej.reject("hand", "stale_stamp", "old")
    rej.fire("hand.human", "silent")
    v = rej.values()
    assert v == {"rejected_total": 4, "watchdog_total": 1, "rejected.hand.stale_stamp": 4,
                 "watchdog.hand.human": 1}
    assert len(lines) == 3 and lines[1].endswith("[rejected.hand.stale_stamp: 4 so far]")
