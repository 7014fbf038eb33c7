"""The simulated human's hand, written down for tests, calibration and evaluation.

The same motion model as hrc_sim's human core (and the paper's): pick a random remaining can,
move the hand straight toward it at a set speed with Gaussian noise on every step, linger to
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
    """Hand motion parameters (SI)."""

    speed: float = 0.5            # m/s along the straight line
    noise: float = 0.01           # std of the Gaussian position noise per step and axis, m
    dt: float = 0.1               # s between hand points (the hand topic's rate)
    grasp_time_s: float = 0.5     # linger at the can
    drop_time_s: float = 0.3      # linger at the drop-off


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
    """Stand-in tables: cans on a 0.8 x 1.2 m table in front of the robot, human across it."""
    counts = {"default": (2, 3), "cans12": (3, 4), "cans24": (4, 6), "two_humans": (2, 3)}
    if name not in counts:
        raise ValueError(f"unknown layout {name!r}; choose from {sorted(counts)}")
    rows, cols = counts[name]
    xs = np.linspace(0.45, 0.85, rows)
    ys = np.linspace(-0.45, 0.45, cols)
    goals = np.array([(x, y, 0.80) for x in xs for y in ys])
    ids = [f"can_{i}" for i in range(len(goals))]
    if name == "two_humans":
        starts = np.array([[1.35, -0.35, 1.0], [1.35, 0.35, 1.0]])
        dropoffs = np.array([[1.30, -0.75, 0.95], [1.30, 0.75, 0.95]])
    else:
        starts = np.array([[1.35, 0.0, 1.0]])
        dropoffs = np.array([[1.30, -0.70, 0.95]])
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
    """One seeded episode: the hand takes cans in random order until none (or max_cans) is left."""
    rng = np.random.default_rng(rng)
    goals = np.asarray(goals, dtype=float)
    ids = [str(g) for g in goal_ids]
    remaining = list(ids)
    pos = dict(zip(ids, goals))
    p = np.asarray(start, dtype=float).copy()
    drop = np.asarray(dropoff, dtype=float)
    step = model.speed * model.dt
    ts, hands, phases, truth, rem = [], [], [], [], []
    t = 0.0

    def emit(phase, goal):
        nonlocal t
        ts.append(t)
        hands.append(p.copy())
        phases.append(phase)
        truth.append(goal)
        rem.append(tuple(remaining))
        t = round(t + model.dt, 9)

    def move_to(target, phase, goal):
        nonlocal p
        while True:
            d = target - p
            dist = float(np.linalg.norm(d))
            if dist <= step:
                p = target + rng.normal(0.0, model.noise, 3)
                return
            p = p + d * (step / dist) + rng.normal(0.0, model.noise, 3)
            emit(phase, goal)

    def linger(duration, phase, goal):
        nonlocal p
        for _ in range(int(round(duration / model.dt))):
            emit(phase, goal)
            p = p + rng.normal(0.0, model.noise, 3) * 0.3

    emit(IDLE, None)
    taken = 0
    while remaining and (max_cans is None or taken < max_cans):
        goal = remaining[int(rng.integers(len(remaining)))]
        move_to(pos[goal], REACH, goal)
        remaining.remove(goal)          # the world removes the can when the hand arrives
        taken += 1
        linger(model.grasp_time_s, GRASP, goal)
        move_to(drop, CARRY, goal)
        linger(model.drop_time_s, IDLE, None)
    return Episode(np.array(ts), np.array(hands), np.array(phases), truth, rem, ids, goals)
