"""The planner's brake as the world executes it (no DDS): an empty trajectory is the world's
own stop, the fastest within the velocity, acceleration and jerk limits from the arm's state.
From a cruise it is at rest after v / a + a / j, decelerating all the way, on the line the
arm was moving along; from inside an acceleration ramp it is still on that line."""
import numpy as np
import pytest

from hrc_sim.trajectory import Tracker, Trajectory, line_limits

DT = 0.01                   # the world's step


def cruise(robot, speed: float):
    """A tracker moving at `speed` (pan; the lift at -0.3 of it) along a long line."""
    q0 = robot.home.copy()
    q0[0] = -1.9
    direction = np.zeros(6)
    direction[0], direction[1] = 1.0, -0.3
    tracker = Tracker(q0, robot.velocity_limits, robot.acceleration_limits, robot.jerk_limits, DT)
    end = q0 + 3.5 * direction / np.max(np.abs(direction))
    end[1] = max(end[1], robot.joint_lower[1] + 0.1)
    tracker.start(Trajectory(np.array([0.01]), end[None, :]))
    # the safety layer's speed scale caps the speed: the arm cruises at `speed`
    tracker.scale = speed / line_limits((end - q0) / np.linalg.norm(end - q0),
                                        robot.velocity_limits) / np.max(np.abs(direction)) \
        * np.linalg.norm(direction) if speed < np.pi else 1.0
    steps = 0
    while (np.max(np.abs(tracker.v)) < speed - 1e-6 or np.any(np.abs(tracker.a) > 1e-9)) \
            and steps < 200:
        tracker.step()
        steps += 1
    return tracker, q0, end


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0, 3.0])
def test_the_world_stop_is_at_rest_after_v_over_a_plus_the_jerk_ramp(robot, speed):
    tracker, q0, end = cruise(robot, speed)
    v0 = float(np.max(np.abs(tracker.v)))
    tracker.hold()
    speeds, off = [], 0.0
    u = (end - q0) / np.linalg.norm(end - q0)
    while tracker.active and len(speeds) < 500:
        tracker.step()
        speeds.append(float(np.max(np.abs(tracker.v))))
        d = tracker.q - q0
        off = max(off, float(np.linalg.norm(d - (d @ u) * u)))
    a, j = robot.acceleration_limits[0], robot.jerk_limits[0]
    assert len(speeds) * DT <= v0 / a + a / j + DT         # at rest when the limits allow
    assert np.all(np.diff(speeds) <= 1e-12)                # decelerating all the way
    assert off < 1e-9                                      # on the line it moved along


def test_a_stop_from_inside_the_acceleration_ramp_stays_on_the_line(robot):
    q0 = robot.home.copy()
    q0[0] = -1.9
    end = q0 + np.array([3.0, -0.9, 0.4, 0.0, 0.0, 0.0])
    tracker = Tracker(q0, robot.velocity_limits, robot.acceleration_limits, robot.jerk_limits, DT)
    tracker.start(Trajectory(np.array([0.01]), end[None, :]))
    for _ in range(10):
        tracker.step()
    assert abs(tracker.a[0]) > 1.0                         # still accelerating
    tracker.hold()
    u = (end - q0) / np.linalg.norm(end - q0)
    while tracker.active:
        tracker.step()
        d = tracker.q - q0
        assert np.linalg.norm(d - (d @ u) * u) < 1e-9
    assert not tracker.moving
