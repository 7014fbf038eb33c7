"""A decision's trajectory is sent as from the joint state it was planned from."""
import numpy as np

from hrc_planner.pomdp.planners import align_to_now


def test_a_late_trajectory_keeps_its_path_and_drops_what_is_past():
    pts = np.arange(3)[:, None] * np.ones((3, 6))
    times = np.array([0.1, 0.2, 0.3])
    w, t = align_to_now(pts, times, 0.07)
    assert np.allclose(t, [0.03, 0.13, 0.23])          # the same schedule, 70 ms on
    assert np.array_equal(w, pts)
    w, t = align_to_now(pts, times, 0.15)              # the first way point is past
    assert np.allclose(t, [0.05, 0.15]) and np.array_equal(w, pts[1:])
    w, t = align_to_now(pts, times, 0.0)
    assert np.allclose(t, times)


def test_a_trajectory_wholly_past_keeps_its_last_point_soon():
    hold = np.ones((1, 6))
    w, t = align_to_now(hold, np.array([0.1]), 0.2)
    assert np.array_equal(w, hold) and np.allclose(t, [0.01])
    w, t = align_to_now(hold, np.array([0.1]), -1.0)   # a clock step back is no time
    assert np.allclose(t, [0.1])
