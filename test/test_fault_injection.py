"""Fault injection with real processes: kill -9 the human, the belief tracker or the planner
in the middle of an episode of the whole stack (world, human, belief tracker, planner).

Each test waits until the arm moves, SIGKILLs one node's process group and measures, on the
world's /joint_states, the time from the kill until the arm is at rest (every joint slower
than REST_SPEED) for good. A joint state's stamp is when the state holds, on the same wall
clock as the kill: the robot's own clock, also while a busy simulator process catches up.
The requirement: a killed node stops the arm within 0.3 s, that is, the stop begins within
STOP_WITHIN_S, so the arm is at rest within STOP_WITHIN_S plus the braking time from the
fastest it moved after the kill at the world's stop (v / a + a / j: no controller stops
faster than its acceleration and jerk limits allow); the other nodes keep running; after the
killed node is started again the episode completes. The test depends on wall-clock time by
nature: it measures a real-time requirement of real processes.
The stop after a dead human or belief tracker comes from the planner's watchdogs
(hand_timeout_s, belief_timeout_s); after a dead planner from the world's dead-man watchdog
(command_timeout_s 0.2 s).

Set HRC_FAULT_LOG=<file> to append each measurement as a JSON line (for repeated runs).
"""
from __future__ import annotations

import json
import math
import os
import signal
import time

import pytest
from hrc_msgs.msg import PlannerStatus, TaskStatus
from sensor_msgs.msg import JointState

from harness import reliable

STOP_WITHIN_S = 0.3        # kill -9 of a node stops the arm within 0.3 s
REST_SPEED = 1e-3          # rad/s: every joint slower than this is "at rest"
MOVING_SPEED = 0.3         # rad/s: the kill comes while some joint moves at least this fast
WINDOW_S = 1.0             # s after the kill in which the arm must come to rest and stay
A_MAX = 2 * math.pi        # rad/s^2: the UR5e's joint acceleration limit (hrc_prm's model)
STOP_DECEL = A_MAX  # the world's stop (an empty trajectory) brakes at the limit ...
JERK_RAMP_S = 0.01  # ... after its jerk ramps: a / j (hrc_prm.robot.JERK_LIMITS)
JOINT_PERIOD_S = 0.01      # the world's joint states: the resolution of every time measured


def argv(g, name):
    return {
        # the retreat off: it may move the arm away from a closing hand after the kill, and
        # these tests time the watchdogs' stop (the retreat has its own in test_world_safety)
        "world": [g.exe("hrc_sim", "world"), "--ros-args", "-p", "scenario:=default",
                  "-p", "retreat_enabled:=false"],
        "human": [g.exe("hrc_sim", "human"), "--ros-args", "-p", "scenario:=default",
                  "-p", "seed:=1"],
        "belief_tracker": [g.exe("hrc_belief", "belief_tracker"), "--ros-args",
                           "-p", "human_ids:=['*']"],
        "planner": [g.exe("hrc_planner", "planner"), "--ros-args", "-p", "scenario:=default",
                    "-p", "time_budget_s:=0.05"],
    }[name]


def stamp(m) -> float:
    return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec


def speed(m) -> float:
    return max((abs(v) for v in m.velocity), default=math.inf)


def start_stack(g):
    """World, belief tracker and planner first (the planner loads its roadmap), then the
    human: the same nodes and parameters as scripts/run_stack.sh."""
    procs = {}
    procs["world"] = g.start("world", argv(g, "world"))
    procs["belief_tracker"] = g.start("belief_tracker", argv(g, "belief_tracker"))
    procs["planner"] = g.start("planner", argv(g, "planner"))
    g.wait_for_topic("/planner/status", timeout=60)
    g.wait_for_subscriber("/human/hand", timeout=60, subscribers=3)   # world, belief, planner
    procs["human"] = g.start("human", argv(g, "human"))
    return procs


def peak_after(joints, t_kill: float, t_rest: float) -> tuple[float, float]:
    """(time from t_kill, speed) of the fastest joint state between the kill and rest."""
    window = [m for m in joints.messages if t_kill <= stamp(m) <= t_rest]
    if not window:
        return 0.0, 0.0
    peak = max(window, key=speed)
    return stamp(peak) - t_kill, speed(peak)


def rest_after(joints, t_kill: float) -> tuple[float | None, float]:
    """(time from t_kill to the first joint state from which the arm stays at rest, the
    speed just before the kill)."""
    msgs = joints.messages
    before = [m for m in msgs if stamp(m) < t_kill]
    after = [m for m in msgs if stamp(m) >= t_kill]
    t_rest = None
    for m in reversed(after):
        if speed(m) >= REST_SPEED:
            break
        t_rest = stamp(m)
    return (None if t_rest is None else t_rest - t_kill), (speed(before[-1]) if before else math.nan)


# A dead human silences the belief tracker too (it publishes a belief per hand point), so
# either of the planner's watchdogs may be the first to brake: both are the watchdog's stop.
@pytest.mark.realtime
@pytest.mark.parametrize("victim,reason", [("human", ("stale hand", "stale belief")),
                                           ("belief_tracker", ("stale belief",)),
                                           ("planner", None)],
                         ids=("human", "belief_tracker", "planner"))
def test_kill_9_stops_the_arm_and_the_episode_completes_after_a_restart(ros_graph, victim, reason):
    g = ros_graph
    joints = g.collect("/joint_states", JointState, qos=reliable(200))
    status = g.collect("/task_status", TaskStatus, qos=reliable(10, transient_local=True))
    planner_status = g.collect("/planner/status", PlannerStatus, qos=reliable(200))
    procs = start_stack(g)

    # The arm moves (the planner took over from the human's first reach).
    joints.wait_for(lambda ms: bool(ms) and speed(ms[-1]) >= MOVING_SPEED, timeout=60)
    assert not any(m.done for m in status.messages), "the episode ended before the fault"
    t_kill = time.time()
    procs[victim].signal_group(signal.SIGKILL)
    procs[victim].popen.wait(timeout=10)

    joints.wait_for(lambda ms: bool(ms) and stamp(ms[-1]) >= t_kill + WINDOW_S, timeout=30)
    stop_s, v_kill = rest_after(joints, t_kill)
    others = {n: p.alive() for n, p in procs.items() if n != victim}
    braked = [m for m in planner_status.messages if stamp(m) >= t_kill and m.action == "brake"]
    record = {"victim": victim, "kill_to_rest_s": stop_s, "speed_at_kill_rad_s": v_kill,
              "first_brake_status_s": (stamp(braked[0]) - t_kill) if braked else None,
              "domain": g.domain_id, "time": time.strftime("%Y-%m-%dT%H:%M:%S"),
              "profile": [(round(stamp(m) - t_kill, 3), round(speed(m), 3))
                          for m in joints.messages if -0.05 <= stamp(m) - t_kill <= 0.6][::2]}
    print(f"\nFAULT {json.dumps({k: v for k, v in record.items() if k != 'profile'})}")
    if os.environ.get("HRC_FAULT_LOG"):
        with open(os.environ["HRC_FAULT_LOG"], "a") as f:
            f.write(json.dumps(record) + "\n")

    assert all(others.values()), f"a node died with the {victim}: {others}"
    if reason is not None:      # the planner's watchdog (not luck) stopped the arm
        assert braked and all(any(r in m.reason for r in reason) for m in braked[:3]), \
            [m.reason for m in braked[:3]]
    assert stop_s is not None, (f"the arm was still moving {WINDOW_S} s after the {victim} "
                                f"was killed (speed at the kill {v_kill:.2f} rad/s)")
    restart = g.start(f"{victim}_restarted", argv(g, victim))
    done = status.wait_for(lambda ms: any(m.done for m in ms), timeout=120)
    assert restart.alive() and all(p.alive() for n, p in procs.items() if n != victim)
    final = [m for m in done if m.done][-1]
    assert final.total == 6 and not final.remaining_ids
    # The stop begins within STOP_WITHIN_S: the arm is at rest within that plus the braking
    # time from the fastest it moved after the kill, at STOP_DECEL.
    t_peak, v_peak = peak_after(joints, t_kill, t_kill + stop_s)
    braking_s = v_peak / STOP_DECEL + JERK_RAMP_S
    assert stop_s <= STOP_WITHIN_S + braking_s + JOINT_PERIOD_S, (
        f"the arm came to rest {stop_s:.3f} s after the {victim} was killed: the stop did not "
        f"begin within {STOP_WITHIN_S} s (peak {v_peak:.2f} rad/s at {t_peak:.3f} s, from which "
        f"braking takes {braking_s:.3f} s); (s from the kill, rad/s): {record['profile']}")
