"""The planner's control loop without DDS: brakes on stale input (counted once per stale
spell, sent again every step); plans when every input is fresh; times each trajectory from the
joint state it was planned from; voids a plan overtaken by a brake; arms its watchdogs once
every input was fresh together."""
import numpy as np
import pytest

from hrc_planner.config import PlannerConfig, build_stack
from hrc_planner.control_loop import Command, ControlLoop, PlanRequest
from hrc_planner.inputs import SceneObjectIn
from hrc_planner.pomdp.planners import Decision


@pytest.fixture(scope="module")
def stack():
    return build_stack(PlannerConfig.shipped(algorithm="greedy"), warm_up=False)


class Feed:
    """Inputs of the default table as the nodes publish them, on a clock the test drives."""

    def __init__(self, stack, events=None):
        self.events = [] if events is None else events
        self.loop = ControlLoop(stack, event=lambda what, detail: self.events.append(what))
        self.sc = stack.scenario
        self.q = np.asarray(stack.robot.home, float)
        self.qdot = np.zeros(6)
        self.hand = np.asarray(self.sc.humans[0].start, float)
        self.t = 100.0

    def joints(self, t=None, q=None, qdot=None):
        t = self.t if t is None else t
        q = self.q if q is None else q
        qdot = self.qdot if qdot is None else qdot
        return self.loop.on_joint_state(self.loop.joint_names, q, qdot, t, self.t)

    def scene(self):
        self.loop.on_scene([SceneObjectIn(c.id, tuple(c.position), c.radius, c.height)
                            for c in self.sc.cans], self.sc.name, "world")

    def hand_and_belief(self):
        self.loop.on_hand("human", self.hand, "world", self.t, self.t)
        ids = self.loop.goal_ids
        self.loop.on_belief("human", ids, np.full(len(ids), 1 / len(ids)), "human", self.t, self.t)

    def all(self):
        self.joints()
        self.scene()
        self.hand_and_belief()

    def advance(self, dt):
        self.t += dt


def decision_for(loop, request, points=3):
    wp = np.repeat(request.input.q[None, :], points, axis=0) + 0.01 * np.arange(1, points + 1)[:, None]
    return Decision(0, "move_to_goal", 0, wp, 0.1 * np.arange(1, points + 1), 0.02, {"trials": 12})


def test_it_brakes_until_every_input_has_arrived(stack):
    f = Feed(stack)
    out = f.loop.step(f.t)
    assert isinstance(out, Command) and out.action == "brake"
    assert out.waypoints is not None and out.waypoints.shape == (0, 6)   # the world's stop
    assert "stale joint state" in out.reason and "no scene" in out.reason
    f.joints()
    out = f.loop.step(f.t)
    assert out.action == "brake" and "stale hand human" in out.reason
    assert out.waypoints.shape == (0, 6)      # the stop again, every control step ...
    assert f.loop.counters["stale_brakes"] == 1   # ... counted once per stale spell
    f.scene()
    f.hand_and_belief()
    assert isinstance(f.loop.step(f.t), PlanRequest)


def test_a_decision_is_timed_from_the_joint_state_it_was_planned_from(stack):
    f = Feed(stack)
    f.all()
    f.advance(0.01)
    req = f.loop.step(f.t)                   # the joint state is 10 ms old
    assert isinstance(req, PlanRequest) and req.planned_at == pytest.approx(f.t - 0.01)
    f.advance(0.04)                          # the search took 40 ms
    f.joints()
    f.hand_and_belief()
    cmd = f.loop.complete(req, decision_for(f.loop, req), f.t)
    assert cmd.action == "move_to_goal"
    assert np.allclose(cmd.times, [0.05, 0.15, 0.25])   # 50 ms of the plan are past
    assert f.loop.counters["decisions"] == 1 and f.loop.in_flight is None


def test_a_step_while_the_last_search_runs_is_an_overrun(stack):
    f = Feed(stack)
    f.all()
    req = f.loop.step(f.t)
    assert f.loop.step(f.t) is None and f.loop.counters["overruns"] == 1
    f.loop.complete(req, decision_for(f.loop, req), f.t)
    assert isinstance(f.loop.step(f.t), PlanRequest)


def test_a_stale_hand_brakes_once_along_the_motion_and_fires_its_watchdog(stack):
    f = Feed(stack)
    f.all()
    assert f.loop.readiness(f.t) == (True, "inputs fresh") and f.loop.armed   # no world: at once
    f.qdot = np.array([0.3, -0.2, 0.1, 0.0, 0.0, 0.0])
    t0 = f.t
    for _ in range(10):                      # joint states keep coming, the hand does not
        f.advance(0.02)
        f.joints()
        f.loop.on_belief("human", f.loop.goal_ids, np.full(6, 1 / 6), "human", f.t, f.t)
        out = f.loop.watchdog(f.t)
        if f.t - t0 <= stack.config.hand_timeout_s:
            assert out is None
        elif out is not None:
            break
    assert out is not None and out.action == "brake" and "stale hand human" in out.reason
    assert f.events == ["hand.human"] and f.loop.counters["watchdog_brakes"] == 1
    assert out.waypoints.shape == (0, 6)     # the world's own stop, along its motion
    f.advance(0.02)
    f.joints()
    assert f.loop.watchdog(f.t) is None      # once per stale spell
    again = f.loop.step(f.t)
    assert again.action == "brake" and again.waypoints.shape == (0, 6)   # repeated, not counted
    assert f.loop.counters["watchdog_brakes"] == 1
    assert f.loop.watchdog_firings() == 1


def test_a_stalled_process_still_brakes_at_once(stack):
    """The stop needs no joint state (the world stops from its own), so a loop whose inputs
    all went old together brakes on the spot."""
    f = Feed(stack)
    f.all()
    f.loop.readiness(f.t)
    f.advance(0.3)                           # this process stalled: every input is old
    out = f.loop.watchdog(f.t)
    assert out.action == "brake" and out.waypoints.shape == (0, 6) and f.loop.braking


def test_a_plan_overtaken_by_a_brake_is_void_and_the_next_step_plans_again(stack):
    f = Feed(stack)
    f.all()
    f.loop.readiness(f.t)
    req = f.loop.step(f.t)
    f.advance(0.15)                          # the hand went silent during the search ...
    f.joints()
    f.loop.on_belief("human", f.loop.goal_ids, np.full(6, 1 / 6), "human", f.t, f.t)
    assert f.loop.watchdog(f.t).action == "brake"
    f.advance(0.01)
    f.joints()
    f.hand_and_belief()                      # ... and is back when the search returns
    assert f.loop.complete(req, decision_for(f.loop, req), f.t) is None
    assert f.loop.counters["voided_decisions"] == 1
    nxt = f.loop.step(f.t)
    assert isinstance(nxt, PlanRequest)
    cmd = f.loop.complete(nxt, decision_for(f.loop, nxt), f.t)
    assert cmd.action == "move_to_goal" and not f.loop.braking


def test_a_decision_returned_after_an_input_went_stale_is_replaced_by_a_brake(stack):
    f = Feed(stack)
    f.all()
    req = f.loop.step(f.t)
    f.advance(0.2)
    f.joints()
    cmd = f.loop.complete(req, decision_for(f.loop, req), f.t)
    assert cmd.action == "brake" and "stale" in cmd.reason


def test_watchdogs_fire_only_once_armed(stack):
    f = Feed(stack)
    f.joints()
    f.hand_and_belief()                      # every input but the scene ...
    f.advance(0.5)
    f.joints()
    f.loop.watchdog(f.t)
    assert f.events == [] and f.loop.watchdog_firings() == 0   # ... a slow start, not a fault
    f.scene()
    f.hand_and_belief()
    f.loop.on_task_status(False)             # a world that holds its episode clock
    assert f.loop.readiness(f.t)[0] and not f.loop.armed
    f.advance(0.5)                           # a stall while the graph starts up
    f.joints()
    f.loop.watchdog(f.t)
    assert f.events == [] and f.loop.watchdog_firings() == 0
    f.loop.on_task_status(True)              # the episode runs: the next fresh moment arms
    f.hand_and_belief()
    f.loop.watchdog(f.t)
    assert f.loop.armed
    f.advance(0.5)
    f.joints()
    f.loop.watchdog(f.t)
    assert sorted(f.events) == ["belief.human", "hand.human"] and f.loop.watchdog_firings() == 2


def test_bad_inputs_are_counted_and_change_nothing(stack):
    f = Feed(stack)
    f.all()
    f.loop.on_hand("human", [np.nan, 0, 1], "world", f.t + 0.01, f.t)
    f.loop.on_belief("human", ["can_0"], [2.0], "human", f.t, f.t)
    f.loop.on_joint_state(f.loop.joint_names[:5], f.q[:5], [], f.t + 0.01, f.t)
    c = f.loop.rejections.counts
    assert c["rejected.hand.non_finite"] == 1 and c["rejected.goal_belief.not_normalised"] == 1
    assert c["rejected.joint_state.joint_names"] == 1
    assert np.allclose(f.loop.hands["human"], f.hand)
    assert isinstance(f.loop.step(f.t), PlanRequest)


def test_the_hand_velocity_is_low_passed_from_stamped_points(stack):
    f = Feed(stack)
    v = np.array([0.5, 0.0, 0.0])
    for i in range(40):
        f.loop.on_hand("human", f.hand + v * 0.02 * i, "world", f.t + 0.02 * i, f.t + 0.02 * i)
    assert np.allclose(f.loop.hand_vel["human"], v, atol=1e-3)


def test_the_summary_has_the_decision_percentiles(stack):
    f = Feed(stack)
    f.all()
    for _ in range(3):
        req = f.loop.step(f.t)
        f.loop.complete(req, decision_for(f.loop, req), f.t)
    s = f.loop.summary()
    assert s["decisions"] == 3 and s["decision_time_p99_s"] == pytest.approx(0.02)
    assert s["trials"] == [12, 12, 12] and s["watchdog_firings"] == 0
