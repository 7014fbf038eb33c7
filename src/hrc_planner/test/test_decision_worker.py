"""The planner node's search in a worker process decides what the same planner decides in
this process, and a dead worker is reported instead of waited for."""
import threading

import numpy as np

from hrc_planner.config import PlannerConfig, build_stack
from hrc_planner.decision_worker import ProcessDecider
from hrc_planner.pomdp.planners import PlannerInput


def test_the_worker_process_returns_the_in_process_decision():
    cfg = PlannerConfig.shipped(time_budget_s=0.0, trials_per_step=6, seed=3)
    local = build_stack(cfg, warm_up=False)
    sc = local.scenario
    g = len(local.roadmap.goal_ids)
    inp = PlannerInput(np.asarray(local.robot.home, float), [np.asarray(sc.humans[0].start, float)],
                       np.ones(g, bool), [np.full(g, 1.0 / g)], qdot=np.zeros(6),
                       hand_velocities=[np.zeros(3)])
    results, ready = [], threading.Event()
    got = threading.Event()

    def on_result(seq, decision, error):
        results.append((seq, decision, error))
        got.set()

    d = ProcessDecider(cfg, on_result, on_ready=lambda s: ready.set())
    try:
        assert ready.wait(120), "the worker did not warm up"
        assert d.submit(7, inp)
        assert got.wait(60)
        seq, remote, error = results[0]
        assert seq == 7 and error == ""
        mine = local.planner.decide(inp)
        assert (remote.action, remote.kind, remote.target) == (mine.action, mine.kind, mine.target)
        assert np.allclose(remote.waypoints, mine.waypoints) and np.allclose(remote.times, mine.times)
        assert remote.stats["trials"] == mine.stats["trials"] == 6
        got.clear()
        d.proc.kill()                  # the worker dies: the node hears of it, it does not hang
        assert got.wait(20)
        assert results[-1][0] is None and results[-1][1] is None and "exited" in results[-1][2]
        assert not d.submit(8, inp)
    finally:
        d.close()
