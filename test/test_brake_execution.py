"""The planner's watchdog stop as the world executes it (no DDS): the stopping path of the
control loop, followed by the world's trajectory tracker, decelerates along the planned
profile and is at rest when the plan says, where a stop sent as its end point alone would
cruise at half speed and brake late (re-accelerating on the way)."""
import numpy as np
import pytest

from hrc_planner.inputs import stopping_path
from hrc_sim.trajectory import Tracker, Trajectory

DT = 0.01                   # the world's step
DECEL_FRACTION = 0.75       # as the control loop plans its stop


def execute_stop(robot, speed: float, spacing):
    """Speeds of the arm, one per world step, from `speed` (pan; the lift at -0.3 of it) to
    rest under the stopping path, and the path's stop time T and profile speed."""
    q0 = robot.home.copy()
    q0[0] = -1.5
    v = np.zeros(6)
    v[0], v[1] = speed, -0.3 * speed
    tracker = Tracker(q0, robot.velocity_limits, robot.acceleration_limits, DT)
    tracker.start(Trajectory(np.array([0.5]), (q0 + 0.5 * v)[None, :]))   # cruising at v
    tracker.v = v.copy()
    tracker.step()
    path, times = stopping_path(tracker.q, tracker.v, robot.acceleration_limits,
                                robot.joint_lower, robot.joint_upper,
                                decel_fraction=DECEL_FRACTION, spacing=spacing)
    tracker.start(Trajectory(times, path))
    speeds = []
    while tracker.active and len(speeds) < 500:
        tracker.step()
        speeds.append(float(np.max(np.abs(tracker.v))))
    t_stop = float(times[-1])
    v_start = float(np.max(np.abs(v)))
    return np.array(speeds), t_stop, lambda t: v_start * np.clip(1.0 - t / t_stop, 0.0, 1.0)


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0, 3.0])
def test_the_arm_follows_the_stopping_profile_and_rests_at_its_end(robot, speed):
    speeds, t_stop, profile = execute_stop(robot, speed, spacing=0.02)
    t = DT * np.arange(1, len(speeds) + 1)
    assert len(speeds) * DT <= t_stop + 3 * DT            # at rest when planned
    assert np.all(speeds <= profile(t) + 0.25)            # never far above the profile


def test_a_stop_sent_as_its_end_point_alone_is_late(robot):
    """What the way points are for (the same tracker, the same stop, one point)."""
    speeds, t_stop, profile = execute_stop(robot, 2.0, spacing=None)
    t = DT * np.arange(1, len(speeds) + 1)
    assert len(speeds) * DT > t_stop + 0.1
    assert np.any(speeds > profile(t) + 0.25)
