"""The episode starts when the graph is ready: the world holds its clock and the human its
hand until every node the world waits for has said ready on /hrc/ready."""
from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PointStamped
from hrc_msgs.msg import NodeReady, TaskStatus

from harness import reliable

from hrc_prm.scenario import load_scenario


def test_the_world_and_the_human_wait_for_every_awaited_node(ros_graph):
    g = ros_graph
    start = np.asarray(load_scenario("default").humans[0].start, float)
    status = g.collect("/task_status", TaskStatus, qos=reliable(50, transient_local=True))
    hands = g.collect("/human/hand", PointStamped, qos=reliable(100))
    ready = g.collect("/hrc/ready", NodeReady, qos=reliable(100, transient_local=True))
    g.start("world", [g.exe("hrc_sim", "world"), "--ros-args", "-p", "scenario:=default",
                      "-p", "wait_for_ready:=human,planner"])
    g.start("human", [g.exe("hrc_sim", "human"), "--ros-args", "-p", "scenario:=default",
                      "-p", "wait_for_start:=true", "-p", "start_delay:=0.0"])
    ready.wait_for(lambda ms: any(m.node == "human" and m.ready for m in ms), timeout=30)
    # The planner has not said ready: for two seconds the clock stands and the hand rests.
    t_end = time.monotonic() + 2.0
    while time.monotonic() < t_end:
        time.sleep(0.1)
    sts = status.wait_for(count=1, timeout=10)
    assert all(not m.started and m.elapsed_s == 0.0 for m in sts), [(m.started, m.elapsed_s) for m in sts]
    hs = hands.wait_for(count=20, timeout=10)
    assert max(np.linalg.norm(np.array([h.point.x, h.point.y, h.point.z]) - start) for h in hs) < 0.02
    # The planner's word (published here) starts the episode: the clock runs, the hand moves.
    pub = g.publisher("/hrc/ready", NodeReady, qos=reliable(1, transient_local=True))
    pub.publish(NodeReady(node="planner", ready=True, detail="test"))
    status.wait_for(lambda ms: any(m.started and m.elapsed_s > 0.5 for m in ms), timeout=20)
    hands.wait_for(lambda ms: np.linalg.norm(np.array([ms[-1].point.x, ms[-1].point.y,
                                                       ms[-1].point.z]) - start) > 0.05, timeout=20)
