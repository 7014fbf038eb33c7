"""Where evaluation episodes come from: hrc_sim's human core on hrc_prm's scenarios when those
packages are importable, else hrc_belief's own copy of the motion model (reach_model).

Both are evaluation-only dependencies, imported inside the functions, so the tracker and its
node never need them.
"""
from __future__ import annotations

import numpy as np

from .reach_model import CARRY, GRASP, IDLE, REACH, Episode, HandModel, Layout, builtin_layout, \
    simulate_episode


def real_core_available() -> bool:
    try:
        import hrc_prm.scenario  # noqa: F401
        import hrc_sim.human  # noqa: F401
    except Exception:  # noqa: BLE001 - missing or half-written package: fall back
        return False
    return True


def load_layout(name: str) -> Layout:
    """The scenario as plain arrays: from hrc_prm when available, else the built-in stand-in."""
    try:
        from hrc_prm.scenario import can_grasp_point, load_scenario
    except Exception:  # noqa: BLE001
        return builtin_layout(name)
    sc = load_scenario(name)
    goals = np.array([can_grasp_point(c) for c in sc.cans], dtype=float)
    starts = np.array([h.start for h in sc.humans], dtype=float)
    drops = np.array([h.dropoff for h in sc.humans], dtype=float)
    lo, hi = sc.table.lower, sc.table.upper
    return Layout(sc.name, list(sc.can_ids), goals, starts, drops,
                  workspace=(tuple(lo - 1.0), tuple(hi + np.array([1.0, 1.0, 1.5]))))


def hrc_sim_episode(scenario: str, seed: int, dt: float, noise: float | None = None,
                    human_index: int = 0, max_steps: int = 20000,
                    robot_period_s: float = 0.0, human: str = "nominal") -> Episode:
    """One episode of hrc_sim's human core, with the world's rule that a can within D_g of
    the hand leaves the table. One hand (the scenario's human `human_index`).

    robot_period_s > 0 stands in for the robot: every that many seconds a random remaining
    can (not one within D_g of the hand) leaves the table, so the hand sometimes loses its
    target and retargets, as in the closed loop. `human` is one of hrc_sim's presets
    (nominal, erratic, fast, curved); `noise` overrides the preset's.
    """
    from hrc_prm.scenario import can_grasp_point, load_scenario
    from hrc_sim.human import humans_for_scenario, preset_params

    sc = load_scenario(scenario)
    params = preset_params(human, **({} if noise is None else {"noise": float(noise)}))
    crowd = humans_for_scenario(sc, params=params, seed=seed,
                                human_ids=[sc.humans[human_index].id])
    hand = crowd.models[0]
    goals = {c.id: np.asarray(can_grasp_point(c), dtype=float) for c in sc.cans}
    d_g = float(sc.distances.d_g)
    remaining = list(sc.can_ids)
    robot_rng = np.random.default_rng([int(seed), 0x526F626F])
    next_take = robot_period_s if robot_period_s > 0 else float("inf")
    ts, ps, phases, truth, rem = [0.0], [hand.position.copy()], [IDLE], [None], [tuple(remaining)]
    for k in range(1, max_steps):
        p = hand.step(dt, remaining)
        # the world: a can leaves when a hand comes within D_g of its grasp point
        remaining = [c for c in remaining if np.linalg.norm(goals[c] - p) > d_g]
        if k * dt >= next_take - 1e-9:
            next_take += robot_period_s
            if remaining:
                remaining.pop(int(robot_rng.integers(len(remaining))))
        phase = int(hand.phase)
        goal = (hand.goal_id or None) if phase == REACH else (hand.carrying or None)
        ts.append(round(k * dt, 9))
        ps.append(p)
        phases.append(phase)
        truth.append(goal if phase in (REACH, GRASP, CARRY) else None)
        rem.append(tuple(remaining))
        if not remaining and phase == IDLE:
            break
    ids = list(sc.can_ids)
    return Episode(np.array(ts), np.array(ps), np.array(phases), truth, rem, ids,
                   np.array([goals[c] for c in ids]))


def make_episodes(scenario: str, reaches: int, seed: int, source: str = "auto",
                  dt: float = 0.1, noise: float = 0.01,
                  robot_period_s: float = 0.0,
                  human: str = "nominal") -> tuple[list[Episode], str]:
    """Seeded episodes (episode i has seed `seed + i`) until at least `reaches` reaches.

    source: "hrc_sim" (the real human core), "model" (reach_model), "auto" (hrc_sim if
    importable). `human`: hrc_sim's preset (the model source has only "nominal").
    Returns the episodes and the source used.
    """
    if source == "auto":
        source = "hrc_sim" if real_core_available() else "model"
    if robot_period_s > 0 and source != "hrc_sim":
        raise ValueError("robot_period_s needs the hrc_sim source (the model does not retarget)")
    if human != "nominal" and source != "hrc_sim":
        raise ValueError(f"human preset {human!r} needs the hrc_sim source")
    episodes, count, i = [], 0, 0
    layout = None if source == "hrc_sim" else load_layout(scenario)
    while count < reaches:
        if source == "hrc_sim":
            ep = hrc_sim_episode(scenario, seed + i, dt, noise, robot_period_s=robot_period_s,
                                 human=human)
        elif source == "model":
            ep = simulate_episode(layout.goal_ids, layout.goals, layout.starts[0],
                                  layout.dropoffs[0], HandModel(dt=dt, noise=noise),
                                  rng=seed + i)
        else:
            raise ValueError(f"unknown source {source!r} (auto, hrc_sim, model)")
        g = np.array([x or "" for x in ep.goal])
        starts = int(np.sum((ep.phase[1:] == REACH)
                            & ((ep.phase[:-1] != REACH) | (g[1:] != g[:-1]))))
        episodes.append(ep)
        count += starts
        i += 1
    return episodes, source
