"""A decision's trajectory is sent as from the joint state it was planned from."""
import numpy as np

from hrc_planner.pomdp.planners import align_to_now


def test_a_late_trajectory_keeps_every_way_point():
    pts = np.arange(3)[:, None] * np.ones((3, 6))
    times = np.array([0.1, 0.2, 0.3])
    w, t = align_to_now(pts, times, 0.07)
    assert np.allclose(t, [0.03, 0.13, 0.23])          # the same schedule, 70 ms on
    assert np.array_equal(w, pts)
    # the first way point is past: it stays (the path is the checked roadmap edges), due now
    w, t = align_to_now(pts, times, 0.15)
    assert np.array_equal(w, pts) and np.allclose(t, [0.001, 0.05, 0.15])
    w, t = align_to_now(pts, times, 0.0)
    assert np.allclose(t, times)


def test_a_trajectory_wholly_past_stays_increasing_and_a_stop_stays_empty():
    pts = np.ones((2, 6))
    w, t = align_to_now(pts, np.array([0.1, 0.2]), 0.5)
    assert np.array_equal(w, pts) and np.all(np.diff(t) > 0) and t[0] > 0
    w, t = align_to_now(pts[:1], np.array([0.1]), -1.0)   # a clock step back is no time
    assert np.allclose(t, [0.1])
    w, t = align_to_now(np.zeros((0, 6)), np.zeros(0), 0.3)
    assert w.shape == (0, 6) and t.shape == (0,)
