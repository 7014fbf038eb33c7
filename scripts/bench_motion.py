#!/usr/bin/env python3
"""scripts/bench_motion.py: how fast the arm moves when it has the table to itself (table + JSON).

For each scenario and seed, the headless runner (hrc_eval.episode, the shipped loop and
world) runs the greedy planner with the person kept at their start (the first reach an hour
away), so the robot clears the table alone. It reports:

- the fastest joint's speed while the arm moves, as a fraction of its limit (median, p90);
- the robot-alone completion time;
- two time-optimal references on the same roadmap paths, in the order the robot took the
  cans (TOPP-RA under the joint velocity and acceleration limits, from and to rest):
  `through nodes`, one smooth path through every roadmap node of the whole tour (it may cut
  corners, so it is a bound the straight edges cannot beat), and `stop at nodes`, each
  straight edge on its own, at rest at every node (what following the edges exactly with
  no blending costs), plus `between cans`, a smooth path through the nodes of each leg from
  rest at one can to rest at the next (the sum of TOPP-RA times between cans). The robot
  takes a can when its tool is within D_g of the grasp point, without a dwell, so it can
  beat the references that come to rest at the grasp node.
  For each reference it also gives the fastest joint's speed fraction while moving (median
  over evenly timed samples): what a time-optimal motion on these paths reaches at best;
- the model-versus-world arrival error: over `--moves` random moves (from rest at a random
  roadmap node to a random can, along the cached path, as the planner commands it), the
  POMDP model's arrival time (its step, run until it takes the can) against the world's
  tracker executing the planner's trajectory (relative error, median, p90, max). The model
  counts whole control steps, so its time is rounded up to one; the error is also given for
  the closed form the step integrates (RoadmapArrays.time_to_goal).

Run with the workspace sourced: `source install/setup.bash; .venv/bin/python
scripts/bench_motion.py`. A benchmark, not a test: the figures are the motion's, not the
machine's, but they change with the planner.
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def toppra_profile(waypoints: np.ndarray, v_max: np.ndarray, a_max: np.ndarray,
                   samples: int = 2000) -> tuple[float, np.ndarray]:
    """TOPP-RA's time-optimal duration, from rest to rest, of the spline through the way
    points (parametrised by cumulative joint-space length), and the fastest joint's speed as
    a fraction of its limit at `samples` evenly spaced times of that profile."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    ta.setup_logging("WARNING")
    seg = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    waypoints, seg = waypoints[keep], seg[seg > 1e-9]
    if len(waypoints) < 2:
        return 0.0, np.zeros(0)
    ss = np.concatenate([[0.0], np.cumsum(seg)])
    path = ta.SplineInterpolator(ss, waypoints, bc_type="clamped")
    inst = algo.TOPPRA([constraint.JointVelocityConstraint(v_max),
                        constraint.JointAccelerationConstraint(a_max)], path,
                       parametrizer="ParametrizeConstAccel",
                       gridpoints=np.linspace(0.0, ss[-1], max(100, 20 * len(ss))))
    traj = inst.compute_trajectory(0.0, 0.0)
    if traj is None:
        raise RuntimeError("TOPP-RA found no parametrisation")
    t = np.linspace(0.0, traj.duration, samples)
    fraction = np.max(np.abs(traj(t, 1)) / v_max, axis=1)
    return float(traj.duration), fraction


def moving_fractions(fractions: list[np.ndarray], floor: float = 0.02) -> tuple[float, float]:
    """Median and p90 of the fastest joint's speed fraction where it exceeds `floor` (the
    arm moves), over evenly timed samples."""
    f = np.concatenate(fractions) if fractions else np.zeros(0)
    f = f[f > floor]
    if not f.size:
        return 0.0, 0.0
    return float(np.median(f)), float(np.percentile(f, 90))


def tour_nodes(roadmap, start_node: int, order: list[str]) -> list[np.ndarray]:
    """Roadmap node indices of each leg: start -> first can -> ... in the order taken."""
    legs, at = [], start_node
    for cid in order:
        g = roadmap.goal_index(cid)
        legs.append(roadmap.path_to_goal(g, at))
        at = int(roadmap.goal_nodes[g])
    return legs


def arrival_agreement(scenario: str, moves: int, seed: int = 0) -> dict:
    """The model's arrival time at a can against the world's, over random moves."""
    from hrc_eval.episode import EpisodeConfig, build_episode_stack
    from hrc_prm.robot import JOINT_NAMES
    from hrc_sim.safety import SafetyParams
    from hrc_sim.world import World, WorldParams

    cfg = EpisodeConfig(scenario=scenario, algorithm="greedy", seed=seed)
    stack = build_episode_stack(cfg)
    m, rm = stack.model, stack.model.rm
    rng = np.random.default_rng(seed)
    far = np.full(3, 1e3)
    step_err, closed_err = [], []
    world = World(stack.scenario, stack.robot,
                  WorldParams(safety=SafetyParams(enabled=False), command_timeout_s=0.0))
    for h in world.hands:
        world.set_hand(h, (50.0, 50.0, 5.0))
    while len(step_err) < moves:
        node, can = int(rng.integers(len(rm.nodes))), int(rng.integers(m.n_cans))
        goal = int(rm.goal_nodes[can])
        if node == goal or not np.isfinite(rm.time_to_goal[can, node]):
            continue
        x = m.make_particles(rng, 1, (node, node, 0.0), [far] * m.n_humans,
                             np.ones(m.n_cans, bool), [np.ones(m.n_cans) / m.n_cans] * m.n_humans)
        waypoints, times = stack.planner.waypoints(x[0], can)
        steps, y = 0, x.copy()
        while m.remaining(y)[0, can] and steps < 1000:
            y, _, _, _ = m.step(y, can, np.full(1, 0.5))
            for h in range(m.n_humans):
                y[0, m.layout.hand(h)] = far
            steps += 1
        world.set_state(rm.nodes[node])
        t0 = world.elapsed
        world.command_trajectory(list(JOINT_NAMES), [(q, t, [0.0] * 6) for q, t in
                                                     zip(waypoints, times)])
        while world.trajectory_active and world.elapsed - t0 < 60.0:
            world.step()
        t_world = world.elapsed - t0 - world.dt   # the step that found it at rest
        step_err.append((steps * m.p.dt - t_world) / t_world)
        closed_err.append((float(rm.time_to_goal[can, node]) - t_world) / t_world)
    world.close()
    out = {"moves": moves}
    for key, err in (("step", step_err), ("closed", closed_err)):
        e = np.abs(np.asarray(err))
        out.update({f"{key}_abs_p50": float(np.percentile(e, 50)),
                    f"{key}_abs_p90": float(np.percentile(e, 90)),
                    f"{key}_abs_max": float(e.max()), f"{key}_mean": float(np.mean(err))})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/bench_motion.py",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default="default,cans12,cans24",
                    help="comma-separated scenario names or paths")
    ap.add_argument("--seeds", type=int, default=1,
                    help="episodes per scenario (seeds 0..N-1; with the person standing still "
                         "the robot's tour is the same for every seed)")
    ap.add_argument("--moves", type=int, default=200,
                    help="random moves per scenario for the model-versus-world arrival error")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "motion.json"),
                    help="write the results as JSON here")
    args = ap.parse_args(argv)

    from hrc_common.provenance import write_results
    from hrc_eval.episode import EpisodeConfig, get_setup, run_episode

    rows = []
    for name in [s.strip() for s in args.scenarios.split(",") if s.strip()]:
        per = []
        for seed in range(args.seeds):
            cfg = EpisodeConfig(scenario=name, algorithm="greedy", seed=seed,
                                human={"start_delay": 3600.0})
            r = run_episode(cfg)
            setup = get_setup(cfg)
            rm, robot = setup.roadmap, setup.robot
            order = [t["id"] for t in r.taken if t["by"] == "robot"]
            legs = tour_nodes(rm, int(rm.start_node), order)
            through = np.vstack([robot.home[None]] + [rm.nodes[leg[1:]] for leg in legs])
            edges = [(rm.nodes[a], rm.nodes[b]) for leg in legs for a, b in zip(leg[:-1], leg[1:])]
            v_max, a_max = robot.velocity_limits, robot.acceleration_limits
            stops = [toppra_profile(np.stack([a, b]), v_max, a_max) for a, b in edges]
            through_s, through_f = toppra_profile(through, v_max, a_max)
            between = [toppra_profile(rm.nodes[leg], v_max, a_max) for leg in legs if len(leg) > 1]
            through_p50, through_p90 = moving_fractions([through_f])
            stop_p50, stop_p90 = moving_fractions([f for _, f in stops])
            per.append({
                "seed": seed, "done": r.done, "robot_cans": len(order),
                "completion_time_s": r.completion_time_s,
                "speed_fraction_p50": r.arm_speed_fraction_p50,
                "speed_fraction_p90": r.arm_speed_fraction_p90,
                "bound_through_nodes_s": through_s,
                "bound_through_nodes_speed_fraction_p50": through_p50,
                "bound_through_nodes_speed_fraction_p90": through_p90,
                "bound_stop_at_nodes_s": sum(t for t, _ in stops),
                "bound_stop_at_nodes_speed_fraction_p50": stop_p50,
                "bound_stop_at_nodes_speed_fraction_p90": stop_p90,
                "bound_between_cans_s": sum(t for t, _ in between),
                "bound_between_cans_speed_fraction_p50": moving_fractions([f for _, f in between])[0],
                "roadmap_edges": len(edges)})
        arrival = arrival_agreement(name, args.moves)
        done = [p for p in per if p["done"]]
        mean = (lambda key: statistics.fmean(p[key] for p in done) if done else None)
        rows.append({"scenario": name, "episodes": len(per), "done": len(done),
                     "completion_time_mean_s": mean("completion_time_s"),
                     "speed_fraction_p50_mean": mean("speed_fraction_p50"),
                     "speed_fraction_p90_mean": mean("speed_fraction_p90"),
                     "bound_through_nodes_mean_s": mean("bound_through_nodes_s"),
                     "bound_stop_at_nodes_mean_s": mean("bound_stop_at_nodes_s"),
                     "bound_between_cans_mean_s": mean("bound_between_cans_s"),
                     "bound_between_cans_speed_fraction_p50_mean":
                         mean("bound_between_cans_speed_fraction_p50"),
                     "bound_through_nodes_speed_fraction_p50_mean":
                         mean("bound_through_nodes_speed_fraction_p50"),
                     "bound_stop_at_nodes_speed_fraction_p50_mean":
                         mean("bound_stop_at_nodes_speed_fraction_p50"),
                     "arrival": arrival, "episodes_detail": per})
    print(f"{'scenario':<10}{'done':>6}{'alone s':>9}{'speed p50':>10}{'speed p90':>10}"
          f"{'between cans s':>15}{'alone / that':>13}{'its p50':>9}"
          f"{'through nodes s':>16}{'stop at nodes s':>16}")
    for r in rows:
        if not r["done"]:
            print(f"{r['scenario']:<10}{0:>3}/{r['episodes']:<2}  (no episode finished)")
            continue
        print(f"{r['scenario']:<10}{r['done']:>3}/{r['episodes']:<2}"
              f"{r['completion_time_mean_s']:>9.2f}{r['speed_fraction_p50_mean']:>10.2f}"
              f"{r['speed_fraction_p90_mean']:>10.2f}{r['bound_between_cans_mean_s']:>15.2f}"
              f"{r['completion_time_mean_s'] / r['bound_between_cans_mean_s']:>13.2f}"
              f"{r['bound_between_cans_speed_fraction_p50_mean']:>9.2f}"
              f"{r['bound_through_nodes_mean_s']:>16.2f}{r['bound_stop_at_nodes_mean_s']:>16.2f}")
    print(f"\nmodel-versus-world arrival error over {args.moves} moves (model - world) / world:")
    print(f"{'scenario':<10}{'step p50':>10}{'step p90':>10}{'step max':>10}"
          f"{'closed p50':>12}{'closed p90':>12}{'closed max':>12}")
    for r in rows:
        a = r["arrival"]
        print(f"{r['scenario']:<10}" + "".join(
            f"{100 * a[k]:>{w}.2f}%" for k, w in (("step_abs_p50", 9), ("step_abs_p90", 9),
                                                   ("step_abs_max", 9), ("closed_abs_p50", 11),
                                                   ("closed_abs_p90", 11), ("closed_abs_max", 11))))
    write_results(args.out, rows, "scripts/bench_motion.py", argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
