"""The simulated human's hand, written down for tests, calibration and evaluation.

The same motion model as hrc_sim's human core (and the paper's): pick a random remaining can,
move the hand straight toward it at a set speed with Gaussian (Wiener) noise, linger to
grasp (the can leaves the table when the hand arrives), carry it to the drop-off point,
linger, pick the next. Scenarios are plain arrays (goal ids and positions, start and drop-off
points), so hrc_belief needs no other package at run time. `builtin_layout` gives tables
shaped like hrc_prm's scenarios for use before (or without) hrc_prm.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

REACH, GRASP, CARRY, IDLE = 0, 1, 2, 3   # as hrc_msgs/HumanGoal
PHASE_NAMES = {REACH: "reach", GRASP: "grasp", CARRY: "carry", IDLE: "idle"}


@dataclass(frozen=True)
class HandModel:
    """Hand motion parameters (SI), with hrc_sim.human.HumanParams' meanings and defaults."""

    speed: float = 0.5            # m/s along the straight line
    noise: float = 0.01           # Gaussian noise, m/sqrt(s) per axis (per step: noise*sqrt(dt))
    dt: float = 0.1               # s between hand points (the hand topic's rate)
    linger: float = 0.4           # s held at the can to grasp it
    drop_pause: float = 0.2       # s held at the drop-off
    grasp_distance: float = 0.05  # m: arrival at a can (the scenario's D_g); the can goes
    dropoff_tolerance: float = 0.02


@dataclass
class Layout:
    """A table as plain arrays: goal ids and positions, and one start/drop-off point per human."""

    name: str
    goal_ids: list[str]
    goals: np.ndarray                  # (N, 3) hand target per can, m
    starts: np.ndarray                 # (H, 3)
    dropoffs: np.ndarray               # (H, 3)
    workspace: tuple = field(default=((-1.0, -1.5, 0.0), (2.5, 1.5, 2.0)))


def builtin_layout(name: str = "default") -> Layout:
    """Stand-in tables shaped like hrc_prm's: robot at the origin, cans on a table in front
    of it (+x), the human across the table. Goals are the cans' top centres (grasp points)."""
    counts = {"default": (2, 3), "cans12": (3, 4), "cans24": (4, 6), "two_humans": (2, 3)}
    if name not in counts:
        raise ValueError(f"unknown layout {name!r}; choose from {sorted(counts)}")
    rows, cols = counts[name]
    xs = np.linspace(0.40, 0.70, rows)
    ys = np.linspace(-0.40, 0.40, cols)
    goals = np.array([(x, y, 0.72 + 0.12) for x in xs for y in ys])
    ids = [f"can_{i}" for i in range(len(goals))]
    if name == "two_humans":
        starts = np.array([[1.20, -0.35, 0.95], [1.20, 0.35, 0.95]])
        dropoffs = np.array([[1.15, -0.70, 0.90], [1.15, 0.70, 0.90]])
    else:
        starts = np.array([[1.20, 0.0, 0.95]])
        dropoffs = np.array([[1.15, -0.60, 0.90]])
    return Layout(name, ids, goals, starts, dropoffs)


@dataclass
class Episode:
    """One human clearing (part of) a table: per-step hand points and ground truth."""

    t: np.ndarray                      # (T,) s
    hand: np.ndarray                   # (T, 3) m
    phase: np.ndarray                  # (T,) REACH/GRASP/CARRY/IDLE
    goal: list                         # (T,) true goal id (None when idle)
    remaining: list                    # (T,) tuple of goal ids still on the table at that step
    goal_ids: list[str]
    goals: np.ndarray


def simulate_episode(goal_ids: Sequence[str], goals: np.ndarray, start: Sequence[float],
                     dropoff: Sequence[float], model: HandModel = HandModel(),
                     rng: np.random.Generator | int = 0, max_cans: int | None = None) -> Episode:
    """One seeded episode: the hand takes cans in random order until none (or max_cans) is left.

    Each emitted step is the state after advancing dt: the hand point, the phase and the true
    goal (the can reached for, grasped or carried; None when idle), and the cans still on the
    table (a can leaves when the hand comes within grasp_distance of it, as the world does).
    """
    rng = np.random.default_rng(rng)
    goals = np.asarray(goals, dtype=float).reshape(-1, 3)
    ids = [str(g) for g in goal_ids]
    pos = dict(zip(ids, goals))
    remaining = list(ids)
    p = np.asarray(start, dtype=float).copy()
    drop = np.asarray(dropoff, dtype=float)
    m = model
    out_t, out_p, out_phase, out_goal, out_rem = [], [], [], [], []
    k = 0

    def emit(phase, goal):
        nonlocal k
        out_t.append(round(k * m.dt, 9))
        k += 1
        out_p.append(p.copy())
        out_phase.append(phase)
        out_goal.append(goal)
        out_rem.append(tuple(remaining))

    def move(target, tolerance):
        """One step straight at `target` (aiming just inside the tolerance) plus noise."""
        nonlocal p
        d = target - p
        dist = float(np.linalg.norm(d))
        travel = min(max(dist - 0.5 * tolerance, 0.0), m.speed * m.dt)
        if travel > 0.0:
            p = p + d / dist * travel + rng.normal(0.0, m.noise * np.sqrt(travel / m.speed), 3)
        return float(np.linalg.norm(target - p)) <= tolerance

    def hold(duration, phase, goal):
        for _ in range(int(round(duration / m.dt))):
            emit(phase, goal)

    emit(IDLE, None)                  # the hand at its start point, before it sets off
    taken = 0
    while remaining and (max_cans is None or taken < max_cans):
        goal = remaining[int(rng.integers(len(remaining)))]
        while True:
            arrived = move(pos[goal], m.grasp_distance)
            if arrived:
                remaining.remove(goal)
                taken += 1
                emit(GRASP, goal)
                break
            emit(REACH, goal)
        hold(m.linger - m.dt, GRASP, goal)
        while not move(drop, m.dropoff_tolerance):
            emit(CARRY, goal)
        emit(IDLE, None)
        hold(m.drop_pause - m.dt, IDLE, None)
    return Episode(np.array(out_t), np.array(out_p), np.array(out_phase), out_goal, out_rem,
                   ids, goals)
