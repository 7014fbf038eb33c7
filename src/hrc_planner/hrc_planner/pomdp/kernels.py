"""The HRC model's step, clearance, arrival times and leaf value, compiled (numba).

A DESPOT trial steps a few hundred scenario rows at a time, through a handful of roadmap
hops each; as numpy expressions over (rows, hops) that cost tens of small array operations
per call, and the search spent most of its time in that overhead (cProfile, hrc_planner's
README). A loop per row does the same arithmetic without the temporaries. HrcModel owns the
state layout and the parameters and builds, once, what the functions here take: the state
columns (a `STATE_COLS` record), the step's arrays (`StepTables`) and its scalars (a
`STEP_PARAMS` record; `RACE_PARAMS` for race_value). They are compiled on first use and
cached next to this file (NUMBA_CACHE_DIR moves the cache).

The scalars are one-element structured arrays, read by field name in compiled code: numba
passes such an array as fast as a plain one, while it types a named tuple field by field in
Python on every call (microseconds for the step's, which a DESPOT decision calls some 60
times). For the same reason `step` passes its StepTables' arrays on as separate arguments.
"""
from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit


class Phase(IntEnum):
    """What a hand is doing; the values are hrc_msgs/HumanGoal's phase constants."""
    REACH = 0     # moving toward its goal can
    GRASP = 1     # lingering at the can it took
    CARRY = 2     # carrying the can to its drop-off
    IDLE = 3      # pausing at the drop-off (or no can left to reach for)


# Where the step finds things in a state row (HrcModel's StateLayout). The hands' columns
# come separately, as `hands`: (H,) int64, the first of each human's x, y, z, goal, phase, timer.
STATE_COLS = np.dtype([
    ("u", np.int64),          # the node the arm last left
    ("v", np.int64),          # the node it moves toward (u == v at a node)
    ("s", np.int64),          # the fraction of edge u -> v covered
    ("speed", np.int64),      # path speed, a fraction of the joint speed limits
    ("heading", np.int64),    # the target the arm last moved toward (-1: none)
    ("cans0", np.int64),      # the first of n_cans 0/1 flags, one per can still on the table
    ("n_cans", np.int64),
    ("step", np.int64),       # the step count
], align=True)

# Every scalar of the step, SI units (from ModelParams and DecisionRules; see step).
STEP_PARAMS = np.dtype([
    ("dt", np.float64),                 # s, control step
    ("dv", np.float64),                 # path speed change per step (acceleration limit x dt)
    ("stop_steps", np.int64),           # steps of a brake from full speed
    ("max_hops", np.int64),             # roadmap hops per step at most
    ("home_action", np.int64),          # the retreat action (-1: none)
    ("r_goal", np.float64),
    ("r_person", np.float64),           # a can a person takes (the team's progress)
    ("r_obs", np.float64),
    ("r_hum", np.float64),
    ("r_sb", np.float64),
    ("r_t", np.float64),
    ("d_g", np.float64),                # m, a hand this near its can takes it
    ("d_obs", np.float64),
    ("d_hum", np.float64),
    ("d_far", np.float64),
    ("hand_radius", np.float64),
    ("contact_margin", np.float64),     # m, clearance below this is touching
    ("shield_band", np.float64),        # m beyond D_hum where the shield lets no move through
    ("touch_margin", np.float64),       # m above contact_margin: a braked arm is touched
    ("reach_per_radian", np.float64),   # m of arm motion per radian, bounds the brake path
    ("stop_d_hum", np.float64),         # m, D_hum + stopping margin (the stopping test)
    ("vmax_max", np.float64),           # rad/s, the fastest joint's speed limit
    ("stride", np.float64),             # m, a hand's travel per step
    ("linger", np.float64),             # s at the can
    ("drop_pause", np.float64),         # s at the drop-off
    ("dropoff_tolerance", np.float64),  # m, a hand this near its drop-off is there
    ("obs_grid", np.float64),           # m, observation cell size
    ("shield_relative", np.bool_),      # the DecisionRules of the same names
    ("shield_band_escape", np.bool_),
    ("shield_stopping", np.bool_),
    # The world's speed and separation monitor (hrc_sim.safety) in the model: the arm's path
    # speed is capped by the largest scale its separation admits (_ssm_cap)
    ("ssm", np.bool_),
    ("ssm_k", np.float64),              # m/s, the hand approach speed K
    ("ssm_tr", np.float64),             # s, reaction time T_r
    ("ssm_z", np.float64),              # m, C + Z_d + Z_r
    ("ssm_tj", np.float64),             # s, the jerk ramps' delay T_j
    ("ssm_ts1", np.float64),            # s, stopping time from full path speed
    # The person's reaction to the arm (hrc_sim.reaction) in the model's hands, off or: the
    # hand slows within react_slow of a moving tool (to react_min at react_stop, stops inside)
    # and waits near its can (within react_slow) while the tool is within react_clear of it
    ("react", np.bool_),
    ("react_slow", np.float64),
    ("react_stop", np.float64),
    ("react_min", np.float64),
    ("react_clear", np.float64),
], align=True)

# The scalars of race_value (from ModelParams and DecisionRules).
RACE_PARAMS = np.dtype([
    ("commit_heading", np.bool_),   # the plan first finishes the can the arm heads for
    ("d_g", np.float64),            # m, a hand this near its can takes it
    ("stride", np.float64),         # m, a hand's travel per step
    ("hold_steps", np.float64),     # steps a lost race keeps the arm waiting after the hand's arrival
    ("discount", np.float64),
    ("r_goal", np.float64),
    ("r_person", np.float64),       # a can a person takes
    ("r_t", np.float64),
    ("dt_s", np.float64),           # s, control step
    ("max_events", np.int64),       # team_value follows this many takes one by one ...
    ("tail_gap", np.float64),       # ... and the rest at one per this many steps
    ("linger_steps", np.float64),   # steps a hand rests at its can
    ("pause_steps", np.float64),    # steps it rests at its drop-off
    # team_value's arm under the world's speed and separation monitor (off: full speed):
    ("ssm", np.bool_),
    ("ssm_c0", np.float64),         # m, tool-hand distance at which the monitor stops the arm
    ("ssm_b", np.float64),          # m more per unit speed scale
    ("ssm_floor", np.float64),      # the smallest scale a leg is timed at (the arm creeps or waits)
], align=True)


def record(dtype: np.dtype, **values) -> np.ndarray:
    """A one-element array of the structured `dtype` with every field set, by name."""
    missing = [n for n in dtype.names if n not in values]
    unknown = [n for n in values if n not in dtype.names]
    if missing or unknown:
        raise ValueError(f"record: missing fields {missing}, unknown fields {unknown}")
    out = np.zeros(1, dtype=dtype)
    for name, value in values.items():
        out[name] = value
    return out


class StepTables(NamedTuple):
    """The arrays the step reads (T targets: the cans, then home if the roadmap has it)."""
    nodes: np.ndarray        # (N, J) joint positions of the roadmap nodes
    vmax: np.ndarray         # (J,) joint speed limits
    dist: np.ndarray         # (T, N) path length to each target
    next_hop: np.ndarray     # (T, N) next node toward each target (-1: none)
    goal_nodes: np.ndarray   # (T,) each target's node
    node_goal: np.ndarray    # (N,) the can whose grasp node this is (-1: none)
    ee: np.ndarray           # (N, 3) end-effector position
    sphere_c: np.ndarray     # (N, P, 3) centres of the spheres that cover the arm's capsules
    sphere_r: np.ndarray     # (P,) their radii
    clearance: np.ndarray    # (N,) arm-scene clearance (table, cans)
    goal_points: np.ndarray  # (G, 3) each can's grasp point
    dropoffs: np.ndarray     # (H, 3) each hand's drop-off
    obs_mult: np.ndarray     # (3 + 3H + G,) int64 multipliers of the observation hash
    # (H, R, 7) the people's known future, R control steps from the search's root (R = 0:
    # none, the hands follow the model): per step x, y, z, goal, phase, timer and the can
    # taken in the step that ended there (-1: none); see _replay_hands
    replay: np.ndarray


@njit(cache=True, nogil=True)
def _edge_time(nodes, vmax, a, b):
    t = 0.0
    for j in range(nodes.shape[1]):
        tj = abs(nodes[b, j] - nodes[a, j]) / vmax[j]
        if tj > t:
            t = tj
    return t


@njit(cache=True, nogil=True)
def rest_to_rest(t_full, alpha):
    """Seconds to cover `t_full` seconds of full-speed motion from rest to rest, the path
    speed (a fraction of the line's speed limit) changing at most `alpha` per second: a
    trapezoid, or a triangle on a short edge. The motion law of the world's tracker on one
    roadmap edge (hrc_sim.trajectory), with alpha lowered to account for its jerk limit
    (RoadmapArrays.path_accel)."""
    if t_full <= 0.0:
        return 0.0
    if not math.isfinite(alpha):
        return t_full
    if t_full >= 1.0 / alpha:
        return t_full + 1.0 / alpha
    return 2.0 * math.sqrt(t_full / alpha)


@njit(cache=True, nogil=True)
def to_rest_time(r, f, alpha):
    """Seconds from path speed f to rest `r` full-speed seconds ahead (the time-optimal
    profile of rest_to_rest, started at speed f; a speed too high to stop in r brakes harder)."""
    if r <= 0.0 or not math.isfinite(alpha):
        return max(r, 0.0)
    if f > 0.0 and f * f / (2.0 * alpha) >= r:
        return 2.0 * r / f
    peak = min(1.0, math.sqrt(0.5 * f * f + alpha * r))
    t1 = (peak - f) / alpha
    d1 = 0.5 * (f + peak) * t1
    d3 = peak * peak / (2.0 * alpha)
    return t1 + max(r - d1 - d3, 0.0) / peak + peak / alpha


@njit(cache=True, nogil=True)
def _advance(x, f, t_full, tau, alpha, go, cap=1.0):
    """Move along one edge of t_full full-speed seconds, from x (full-speed seconds covered)
    at path speed f, for at most tau seconds: toward rest at its end (go) or braking, with the
    path speed at most `cap` (an arm faster than that first slows to it at alpha).
    Returns (x, f, seconds used, arrived at the end)."""
    if go and cap < 1.0:
        if cap <= 1e-9:
            return _advance_free(x, f, t_full, tau, alpha, False, 1.0)
        if f > cap + 1e-12 and math.isfinite(alpha) and f * f / (2.0 * alpha) < t_full - x:
            t_d = (f - cap) / alpha
            if tau <= t_d:
                return x + f * tau - 0.5 * alpha * tau * tau, f - alpha * tau, tau, False
            x1 = x + 0.5 * (f + cap) * t_d
            xe, fe, used, arrived = _advance_free(x1, cap, t_full, tau - t_d, alpha, go, cap)
            return xe, fe, used + t_d, arrived
    return _advance_free(x, f, t_full, tau, alpha, go, cap)


@njit(cache=True, nogil=True)
def _advance_free(x, f, t_full, tau, alpha, go, cap):
    """_advance from a path speed f at most cap (or braking)."""
    r = t_full - x
    if not math.isfinite(alpha):          # no acceleration limit: full speed, instant stops
        if not go:
            return x, 0.0, 0.0, False
        if tau * cap >= r:
            return t_full, 0.0, max(r, 0.0) / cap, True
        return x + tau * cap, cap, tau, False
    if not go:
        t_s = f / alpha
        if tau >= t_s:
            x_new = x + f * f / (2.0 * alpha)
            if x_new >= t_full - 1e-12:
                return t_full, 0.0, t_s, True
            return x_new, 0.0, t_s, False
        return x + f * tau - 0.5 * alpha * tau * tau, f - alpha * tau, tau, False
    if r <= 1e-12:
        return t_full, 0.0, 0.0, True
    if f > 0.0 and f * f / (2.0 * alpha) >= r:
        a_req = f * f / (2.0 * r)
        t_s = 2.0 * r / f
        if tau >= t_s:
            return t_full, 0.0, t_s, True
        return x + f * tau - 0.5 * a_req * tau * tau, f - a_req * tau, tau, False
    peak = min(cap, math.sqrt(0.5 * f * f + alpha * r))
    t1 = (peak - f) / alpha
    d1 = 0.5 * (f + peak) * t1
    d3 = peak * peak / (2.0 * alpha)
    d2 = max(r - d1 - d3, 0.0)
    t2 = d2 / peak
    t3 = peak / alpha
    if tau >= t1 + t2 + t3:
        return t_full, 0.0, t1 + t2 + t3, True
    if tau <= t1:
        return x + f * tau + 0.5 * alpha * tau * tau, f + alpha * tau, tau, False
    if tau <= t1 + t2:
        return x + d1 + peak * (tau - t1), peak, tau, False
    t = tau - t1 - t2
    return x + d1 + d2 + peak * t - 0.5 * alpha * t * t, max(peak - alpha * t, 0.0), tau, False


@njit(cache=True, nogil=True)
def steps_to_goals(u, v, s, f, time_to_goal, nodes, vmax, dt, dv, with_ramp):
    """(K, G) control steps to each can along its cached roadmap path from the arm's place.

    time_to_goal (G, N): seconds from rest at each node (rest at every node on the way,
    rest_to_rest per edge). Without `with_ramp` the rest of the current edge counts at full
    speed (a bound below the truth); with it, the time-optimal profile from path speed f to
    rest at the edge's end, or, for a can whose path turns back on the current edge, the
    stop first and the way back from rest (HrcModel.arrival_steps).
    """
    k = u.shape[0]
    n_goals = time_to_goal.shape[0]
    out = np.empty((k, n_goals))
    alpha = dv / dt
    for i in range(k):
        a, b, t = u[i], v[i], s[i]
        w = _edge_time(nodes, vmax, a, b)
        ahead = (1.0 - t) * w
        back = t * w
        if with_ramp:
            ahead = to_rest_time(ahead, f[i], alpha)
            if f[i] > 0.0 and math.isfinite(alpha):
                back = f[i] / alpha + rest_to_rest(back + f[i] * f[i] / (2.0 * alpha), alpha)
            else:
                back = rest_to_rest(back, alpha)
        for g in range(n_goals):
            if a == b:
                best = time_to_goal[g, a]
            else:
                best = min(time_to_goal[g, a] + back, time_to_goal[g, b] + ahead)
            out[i, g] = math.ceil(best / dt - 1e-9)
    return out


@njit(cache=True, nogil=True)
def race_value(steps, remaining, heading, goals, reaching, hands, goal_points, goal_to_goal,
               params, cans_ahead):
    """Value of the rollout policy's plan per row (HrcModel.race_value has the rules).

    steps (K, G): arrival steps at each can; remaining (K, G) the cans on the table; heading (K,) the can
    the arm heads for; goals, reaching (K, H) each hand's goal and whether it reaches for it;
    hands (K, H, 3); goal_to_goal (G, G) steps between grasp nodes; params: a RACE_PARAMS record.
    """
    prm = params[0]
    commit, d_g, stride, hold_steps = prm.commit_heading, prm.d_g, prm.stride, prm.hold_steps
    discount, goal_reward, time_reward = prm.discount, prm.r_goal, prm.r_t
    k, n_cans = steps.shape
    n_hands = goals.shape[1]
    out = np.empty(k)
    eta = np.empty(n_cans)
    free = np.empty(n_cans)
    row = np.empty(n_cans)
    left = np.empty(n_cans, dtype=np.bool_)
    for i in range(k):
        for g in range(n_cans):
            eta[g] = np.inf
            free[g] = 0.0
            left[g] = remaining[i, g]
            row[g] = steps[i, g] if left[g] else np.inf
        for h in range(n_hands):
            g = min(max(goals[i, h], 0), n_cans - 1)
            if reaching[i, h]:
                dx = goal_points[g, 0] - hands[i, h, 0]
                dy = goal_points[g, 1] - hands[i, h, 1]
                dz = goal_points[g, 2] - hands[i, h, 2]
                e = math.ceil(max(math.sqrt(dx * dx + dy * dy + dz * dz) - d_g, 0.0) / stride)
                eta[g] = min(eta[g], e)
                free[g] = max(free[g], e + hold_steps)
        value = 0.0
        clock = 0.0
        h0 = heading[i]
        for n in range(min(cans_ahead, n_cans)):
            nxt = 0
            for g in range(1, n_cans):
                if row[g] < row[nxt]:
                    nxt = g
            if n == 0 and commit and 0 <= h0 < n_cans and math.isfinite(row[h0]):
                nxt = h0
            t = row[nxt]
            if not math.isfinite(t):
                break
            if t < eta[nxt]:
                value += goal_reward * discount ** max(t - 1.0, 0.0)
            else:
                t = max(t, free[nxt])
            clock = t
            left[nxt] = False
            for g in range(n_cans):
                row[g] = t + goal_to_goal[nxt, g] if left[g] else np.inf
        out[i] = value + time_reward * (1.0 - discount ** clock) / (1.0 - discount)
    return out


@njit(cache=True, nogil=True, inline="always")
def _hand_plan(pl, phase, g, p, goal_points, dropoff, arrive, timer_steps, carry, linger, stride):
    """Fill a hand's plan row for _hand_at from its phase: reaching can g (>= 0), it is there
    at `arrive`, lingers, then carries to the drop-off; grasping, it lingers timer_steps and
    carries; carrying, it carries (`carry` steps from where it is); else it stays."""
    for c in range(3):
        pl[c] = pl[3 + c] = pl[9 + c] = p[c]
    pl[6] = pl[7] = pl[8] = 0.0
    if phase == Phase.REACH and g >= 0:
        for c in range(3):
            pl[3 + c] = goal_points[g, c]
            pl[9 + c] = dropoff[c]
        ex, ey, ez = dropoff[0] - pl[3], dropoff[1] - pl[4], dropoff[2] - pl[5]
        pl[6] = arrive
        pl[7] = arrive + linger
        pl[8] = pl[7] + math.sqrt(ex * ex + ey * ey + ez * ez) / stride
    elif phase == Phase.GRASP or phase == Phase.CARRY:
        for c in range(3):
            pl[9 + c] = dropoff[c]
        pl[7] = timer_steps if phase == Phase.GRASP else 0.0
        pl[8] = pl[7] + carry


@njit(cache=True, nogil=True, inline="always")
def _hand_at(plan, replay, h, t, row_step, out):
    """Hand h's point t steps from now: from the replayed future if there is one, else along
    its plan (row of `plan`: x0, y0, z0, x1, y1, z1, t1, t2, t3 and the drop-off x, y, z: from
    the point now to p1 by t1, held until t2, to the drop-off by t3, held there)."""
    n_rep = replay.shape[1]
    if n_rep > 0:
        j = min(max(int(row_step + t + 0.5), 0), n_rep - 1)
        for c in range(3):
            out[c] = replay[h, j, c]
        return
    t1, t2, t3 = plan[6], plan[7], plan[8]
    if t < t1:
        f = t / t1
        for c in range(3):
            out[c] = plan[c] + f * (plan[3 + c] - plan[c])
    elif t < t2:
        for c in range(3):
            out[c] = plan[3 + c]
    elif t < t3:
        f = (t - t2) / (t3 - t2)
        for c in range(3):
            out[c] = plan[3 + c] + f * (plan[9 + c] - plan[3 + c])
    else:
        for c in range(3):
            out[c] = plan[9 + c]


@njit(cache=True, nogil=True, inline="always")
def _monitor_scale(px, py, pz, plans, replay, i, t, row_step, prm, hand):
    """The speed scale the world's monitor admits for a tool at p with every hand where its
    plan has it at step t: (distance - ssm_c0) / ssm_b, linear as the world's median scale
    against the tool-hand distance (HrcModel's ModelParams.ssm_leaf_offset)."""
    sig = 1.0
    for h in range(plans.shape[1]):
        _hand_at(plans[i, h], replay, h, t, row_step, hand)
        dx, dy, dz = hand[0] - px, hand[1] - py, hand[2] - pz
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        s = (d - prm.ssm_c0) / max(prm.ssm_b, 1e-9)
        if s < sig:
            sig = s
    return min(max(sig, prm.ssm_floor), 1.0)


@njit(cache=True, nogil=True, inline="always")
def _leg_time(a, b, t0, full, plans, replay, i, row_step, prm, hand):
    """Steps of a leg from tool point a to b that takes `full` steps at full speed, starting
    t0 steps from now, under the monitor: full times the mean of 1 / scale at the leg's start,
    middle and end (Simpson's weights), each against the hands where their plans have them."""
    if not prm.ssm or not math.isfinite(full) or full <= 0.0:
        return full
    inv = 0.0
    for k in range(3):
        f = 0.5 * k
        w = 4.0 if k == 1 else 1.0
        inv += w / _monitor_scale(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]),
                                  a[2] + f * (b[2] - a[2]), plans, replay, i, t0 + f * full,
                                  row_step, prm, hand)
    return full * inv / 6.0


@njit(cache=True, nogil=True)
def team_value(steps, remaining, heading, goals, phases, timers, hands, goal_points,
               goal_to_goal, dropoffs, reach_steps, params, sched_t, sched_can, row_step,
               tcp, replay):
    """Value of clearing the table together, per row (HrcModel.race_value has the rules).

    As race_value, but for the team's reward: every can counts, whoever takes it, and the
    time runs until the table is clear. The arm's plan (nearest can first, the heading first
    with commit_heading) and the people's takes are merged in time order. A person takes
    their goal on arrival unless the arm took it first; then they reach again from where
    they are, for the cans left. After a take a person is back at a can every cycle (linger,
    carry to the drop-off, pause, reach: 2 reach_steps[h] of walking) and takes the can the
    arm's plan would come to last. A can a person takes while the arm heads for it keeps the
    arm there until the hand has carried it off (hold_steps), as in race_value. After
    max_events takes the rest go one per tail_gap steps (the arm and the people together).

    phases, timers (K, H): each hand's Phase and phase timer (s); dropoffs (H, 3);
    reach_steps (H,): mean steps from the drop-off to a can. sched_t, sched_can (H, M): a known
    future's takes (the step from the search's root, inf past the last; the can), row_step
    (K,): each row's step from the root: a person takes the scheduled cans at the scheduled
    steps, and is modelled as above after the last or once the arm took one of them.

    With params.ssm each leg of the arm's plan (from the tool point tcp (K, 3) now or the can
    it took last) is timed under the world's speed and separation monitor against the hands
    where they will be (_leg_time): along their first reach, linger and carry, or replay's
    points (H, R, 7) when the future is known. The plan goes to the can it reaches first under
    the monitor: a can near a hand costs the time the monitor holds the arm back.
    """
    prm = params[0]
    commit, d_g, stride, hold_steps = prm.commit_heading, prm.d_g, prm.stride, prm.hold_steps
    discount, r_arm, r_person, r_t = prm.discount, prm.r_goal, prm.r_person, prm.r_t
    dt_linger, dt_pause = prm.linger_steps, prm.pause_steps
    k, n_cans = steps.shape
    n_hands = goals.shape[1]
    out = np.empty(k)
    row = np.empty(n_cans)
    left = np.empty(n_cans, dtype=np.bool_)
    take_at = np.empty(n_hands)       # a person's next take (steps from now)
    take_can = np.empty(n_hands, dtype=np.int64)   # ... of this can (-1: any)
    nxt_sched = np.empty(n_hands, dtype=np.int64)  # the next scheduled take (M: none)
    n_sched = sched_t.shape[1]
    plans = np.zeros((k, n_hands, 12))    # each hand's path for _hand_at
    hand = np.empty(3)
    a_pt = np.empty(3)                    # where the arm's current leg starts
    for i in range(k):
        n_left = 0
        for g in range(n_cans):
            left[g] = remaining[i, g]
            row[g] = steps[i, g] if left[g] else np.inf
            n_left += left[g]
        for h in range(n_hands):
            phase = phases[i, h]
            g = goals[i, h]
            hx, hy, hz = hands[i, h, 0], hands[i, h, 1], hands[i, h, 2]
            ddx, ddy, ddz = dropoffs[h, 0] - hx, dropoffs[h, 1] - hy, dropoffs[h, 2] - hz
            carry = math.sqrt(ddx * ddx + ddy * ddy + ddz * ddz) / stride
            take_can[h] = -1
            if phase == Phase.REACH and 0 <= g < n_cans and left[g]:
                dx = goal_points[g, 0] - hx
                dy = goal_points[g, 1] - hy
                dz = goal_points[g, 2] - hz
                take_at[h] = max(math.ceil(max(math.sqrt(dx * dx + dy * dy + dz * dz) - d_g, 0.0)
                                           / stride), 1.0)
                take_can[h] = g
            elif phase == Phase.GRASP:
                take_at[h] = timers[i, h] / prm.dt_s + carry + dt_pause + reach_steps[h]
            elif phase == Phase.CARRY:
                take_at[h] = carry + dt_pause + reach_steps[h]
            elif phase == Phase.IDLE:
                take_at[h] = max(timers[i, h], 0.0) / prm.dt_s + reach_steps[h]
            else:
                take_at[h] = reach_steps[h]
            if prm.ssm:
                _hand_plan(plans[i, h], phase, take_can[h], hands[i, h], goal_points, dropoffs[h],
                           take_at[h], timers[i, h] / prm.dt_s, carry, dt_linger, stride)
            nxt_sched[h] = n_sched
            for j in range(n_sched):
                c = sched_can[h, j]
                if math.isfinite(sched_t[h, j]) and sched_t[h, j] > row_step[i] and c >= 0 \
                        and left[c]:
                    nxt_sched[h] = j
                    take_at[h] = sched_t[h, j] - row_step[i]
                    take_can[h] = sched_can[h, j]
                    break
        value = 0.0
        clock = 0.0
        first = True
        events = 0
        t_free = 0.0                      # the step the arm's current leg starts
        a_pt[0], a_pt[1], a_pt[2] = tcp[i, 0], tcp[i, 1], tcp[i, 2]
        for _ in range(n_left):
            if events >= prm.max_events:
                break
            events += 1
            nxt = -1
            ta = np.inf
            if first and commit and 0 <= heading[i] < n_cans and math.isfinite(row[heading[i]]):
                nxt = heading[i]
                ta = row[nxt]
                if prm.ssm:
                    ta = t_free + _leg_time(a_pt, goal_points[nxt], t_free, ta - t_free, plans,
                                            replay, i, row_step[i], prm, hand)
            else:
                for g in range(n_cans):
                    if not math.isfinite(row[g]):
                        continue
                    tg = row[g]
                    if prm.ssm:
                        tg = t_free + _leg_time(a_pt, goal_points[g], t_free, tg - t_free, plans,
                                                replay, i, row_step[i], prm, hand)
                    if nxt < 0 or tg < ta:
                        nxt, ta = g, tg
            hp = -1
            for h in range(n_hands):
                if hp < 0 or take_at[h] < take_at[hp]:
                    hp = h
            tp = take_at[hp] if hp >= 0 else np.inf
            if not (math.isfinite(ta) or math.isfinite(tp)):
                break
            if ta <= tp:
                first = False
                value += r_arm * discount ** max(ta - 1.0, 0.0)
                left[nxt] = False
                clock = max(clock, ta)
                for h in range(n_hands):
                    if take_can[h] == nxt:    # taken from under the hand: it reaches again
                        take_at[h] = ta + reach_steps[h]
                        take_can[h] = -1
                        nxt_sched[h] = n_sched
                for g in range(n_cans):
                    row[g] = ta + goal_to_goal[nxt, g] if left[g] else np.inf
                t_free = ta
                a_pt[0], a_pt[1], a_pt[2] = goal_points[nxt, 0], goal_points[nxt, 1], goal_points[nxt, 2]
            else:
                c = take_can[hp]
                if c < 0 or not left[c]:
                    c = -1
                    for g in range(n_cans):     # the can the arm would come to last
                        if left[g] and (c < 0 or row[g] > row[c]):
                            c = g
                value += r_person * discount ** max(tp - 1.0, 0.0)
                left[c] = False
                clock = max(clock, tp)
                take_at[hp] = tp + dt_linger + dt_pause + 2.0 * reach_steps[hp]
                take_can[hp] = -1
                j = nxt_sched[hp] + 1
                while j < n_sched and not (sched_can[hp, j] >= 0 and left[sched_can[hp, j]]
                                           and sched_t[hp, j] - row_step[i] > tp):
                    j += 1
                nxt_sched[hp] = j
                if j < n_sched and math.isfinite(sched_t[hp, j]):
                    take_at[hp] = sched_t[hp, j] - row_step[i]
                    take_can[hp] = sched_can[hp, j]
                if c == nxt and math.isfinite(ta):
                    # the arm was on its way: it waits until the hand has carried the can off
                    t = max(ta, tp + hold_steps)
                    first = False
                    for g in range(n_cans):
                        row[g] = t + goal_to_goal[c, g] if left[g] else np.inf
                    t_free = t
                    a_pt[0], a_pt[1], a_pt[2] = goal_points[c, 0], goal_points[c, 1], goal_points[c, 2]
                else:
                    row[c] = np.inf
        rest = n_left - events
        if rest > 0:
            # past max_events the cans go at the team's mean rate, one per tail_gap steps
            first = max(clock, 1.0)
            q = discount ** prm.tail_gap
            value += r_arm * discount ** (first - 1.0) * q * (1.0 - q ** rest) / (1.0 - q)
            clock = first + rest * prm.tail_gap
        out[i] = value + r_t * (1.0 - discount ** clock) / (1.0 - discount)
    return out


@njit(cache=True, nogil=True)
def takes_upper_bound(steps, remaining, gap, person_gaps, r_arm, r_person, discount):
    """HrcModel.upper_bound per row: the n best takes, n the cans left, of the arm (its first
    at the fewest steps to a remaining can, then one per `gap` steps: r_arm discounted) and
    of each person h (from the next step, one per person_gaps[h]: r_person discounted),
    merged best first. steps (K, G): steps to each can; remaining (K, G)."""
    k, n_cans = steps.shape
    n_hands = person_gaps.shape[0] if r_person > 0.0 else 0
    out = np.empty(k)
    nxt = np.empty(n_hands, dtype=np.int64)
    for i in range(k):
        n_rem = 0
        first = np.inf
        for g in range(n_cans):
            if remaining[i, g]:
                n_rem += 1
                first = min(first, steps[i, g])
        first = max(first, 1.0) if math.isfinite(first) else 0.0
        for h in range(n_hands):
            nxt[h] = 0
        a = 0
        total = 0.0
        for _ in range(n_rem):
            best = r_arm * discount ** (first - 1.0 + a * gap)
            who = -1
            for h in range(n_hands):
                v = r_person * discount ** (nxt[h] * person_gaps[h])
                if v > best:
                    best, who = v, h
            total += best
            if who < 0:
                a += 1
            else:
                nxt[who] += 1
        out[i] = total
    return out


# -- the generative model's step -------------------------------------------------------------
# The step's helpers are inlined into it but for _move_arm, the largest, which it calls three
# times: a call passes every array of its arguments, so _move_arm takes the six it reads.
@njit(cache=True, nogil=True, inline="always")
def _paths(tb):
    """The arrays of `tb` that _move_arm reads."""
    return tb.nodes, tb.vmax, tb.dist, tb.next_hop, tb.goal_nodes, tb.node_goal


@njit(cache=True, nogil=True)
def _move_arm(x, goal, valid, cols, paths, prm, goal_reward, cap=1.0):
    """One control step of the arm of state row x, in place; returns (moved, reward).

    The world's motion law (hrc_sim.trajectory): the arm moves along roadmap edges and comes
    to rest at every node; on an edge its path speed f (a fraction of the line's speed limit,
    the fastest joint at its limit at f = 1) follows the time-optimal profile to rest at the
    edge's end, changing by at most dv per step (_advance). Moving toward a valid target
    follows its cached path; SB (or moving toward a can that is gone, `valid` False) brakes
    along the current edge; turning back on an edge first brakes to (near) rest. At a node
    the arm takes the next hop toward its target (at most max_hops per step); arriving at
    the grasp node of a remaining can takes it (reward goal_reward). paths: (nodes, vmax,
    dist, next_hop, goal_nodes, node_goal) of StepTables. cap: the largest path speed the
    world's speed and separation monitor admits (1: free).
    """
    nodes, vmax, dist, next_hop, goal_nodes, node_goal = paths
    dv, dt = prm.dv, prm.dt
    alpha = dv / dt
    n_targets = dist.shape[0]
    n_joints = nodes.shape[1]
    cans0 = cols.cans0
    reward = 0.0
    u = int(x[cols.u])
    v = int(x[cols.v])
    s = x[cols.s]
    f = x[cols.speed]
    heading = int(x[cols.heading])
    g_safe = min(max(goal, 0), n_targets - 1)
    w = 0.0
    for j in range(n_joints):
        w += (nodes[v, j] - nodes[u, j]) ** 2
    w = math.sqrt(w)
    fwd = (1.0 - s) * w + dist[g_safe, v]
    back = s * w + dist[g_safe, u]
    turn = valid and (v != u) and back < fwd
    go = valid and ((not turn) or f <= dv + 1e-9)
    if go and turn:
        u, v = v, u
        s = 1.0 - s
        f = 0.0
    u0, v0, s0 = u, v, s
    pg = min(max(goal, 0), n_targets - 1)
    budget = dt
    for _ in range(prm.max_hops):
        if u == v:
            if not go or u == goal_nodes[pg]:
                break
            nh = next_hop[pg, u]
            if nh < 0:
                break
            v = nh
            s = 0.0
            f = 0.0
        t_edge = max(_edge_time(nodes, vmax, u, v), 1e-9)
        xe, fe, used, arrived = _advance(s * t_edge, f, t_edge, budget, alpha, go, cap)
        budget -= used
        if arrived:
            u = v
            s = 0.0
            f = 0.0
            ng = node_goal[u]
            if ng >= 0 and x[cans0 + ng] > 0.5:
                x[cans0 + ng] = 0.0
                reward += goal_reward
            if not go:
                break
        else:
            s = min(xe / t_edge, 1.0)
            f = fe
            break
        if budget <= 1e-12:
            break
    if f < 1e-9:
        f = 0.0          # no creeping on rounding residue
    moved = False
    for j in range(n_joints):
        start = nodes[u0, j] + s0 * (nodes[v0, j] - nodes[u0, j])
        end = nodes[u, j] + s * (nodes[v, j] - nodes[u, j])
        if abs(end - start) > 1e-9:
            moved = True
            break
    x[cols.u] = u
    x[cols.v] = v
    x[cols.s] = s
    x[cols.speed] = f if moved else 0.0
    # a move that must first stop to turn back heads for its target already: the leaf value
    # then tells such moves apart by their targets instead of valuing them all as the old one
    x[cols.heading] = goal if valid else heading
    return moved, reward


@njit(cache=True, nogil=True, inline="always")
def _clearance(x, cols, hands, sphere_c, sphere_r, hand_radius):
    """Clearance (m) of state row x's arm to the nearest of the hands whose first columns are
    `hands` (inf with none): the roadmap nodes' covering spheres (sphere_c (N, P, 3),
    sphere_r (P,)) interpolated along the arm's edge, against each hand's point, less the
    hand radius."""
    a = int(x[cols.u])
    b = int(x[cols.v])
    t = x[cols.s]
    best = np.inf
    for p in range(sphere_r.shape[0]):
        cx = sphere_c[a, p, 0] + t * (sphere_c[b, p, 0] - sphere_c[a, p, 0])
        cy = sphere_c[a, p, 1] + t * (sphere_c[b, p, 1] - sphere_c[a, p, 1])
        cz = sphere_c[a, p, 2] + t * (sphere_c[b, p, 2] - sphere_c[a, p, 2])
        for h in range(hands.shape[0]):
            c = hands[h]
            dx = cx - x[c]
            dy = cy - x[c + 1]
            dz = cz - x[c + 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz) - sphere_r[p]
            if d < best:
                best = d
    return best - hand_radius


@njit(cache=True, nogil=True)
def hand_clearance(states, cols, hands, sphere_c, sphere_r, hand_radius):
    """Clearance (m) of every row's arm to the nearest of the hands whose first state columns
    are `hands` (_clearance); cols: a STATE_COLS record."""
    c = cols[0]
    out = np.empty(states.shape[0])
    for i in range(states.shape[0]):
        out[i] = _clearance(states[i], c, hands, sphere_c, sphere_r, hand_radius)
    return out


@njit(cache=True, nogil=True, inline="always")
def _reaction_factor(px, py, pz, tx, ty, tz, ex, ey, ez, moving, prm):
    """The speed fraction of a hand at p reaching for its can at t with the arm's tool at e
    (hrc_sim.human's _react_in_reach on the tool point alone): 0 while the tool is within
    react_clear of the can and the hand within react_slow of it; for a moving tool, 0 within
    react_stop of the hand, rising linearly from react_min there to 1 at react_slow."""
    cx, cy, cz = tx - ex, ty - ey, tz - ez
    hx, hy, hz = tx - px, ty - py, tz - pz
    if math.sqrt(cx * cx + cy * cy + cz * cz) < prm.react_clear and \
            math.sqrt(hx * hx + hy * hy + hz * hz) < prm.react_slow:
        return 0.0
    if not moving:
        return 1.0
    dx, dy, dz = px - ex, py - ey, pz - ez
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    if d >= prm.react_slow:
        return 1.0
    if d <= prm.react_stop:
        return 0.0
    return prm.react_min + (1.0 - prm.react_min) * (d - prm.react_stop) / (prm.react_slow - prm.react_stop)


@njit(cache=True, nogil=True, inline="always")
def _step_hands(x, noise, picks, cols, hands, tb, prm):
    """Every hand of state row x, one step, in place (hrc_sim's human model).

    A hand reaches for its goal in a straight line at its speed (prm.stride per step) with
    the displacement noise[h], takes the can on arrival within D_g and lingers, carries it to
    its drop-off and pauses there, then picks a remaining can uniformly (with picks[h]); so
    does a hand whose can is taken from under it. With prm.react a reaching hand reacts to the
    arm's tool point as hrc_sim's person does (_reaction_factor).
    """
    cans0 = cols.cans0
    n_cans = cols.n_cans
    goal_points, dropoffs = tb.goal_points, tb.dropoffs
    dt = prm.dt
    ex = ey = ez = 0.0
    if prm.react:
        u, v, s = int(x[cols.u]), int(x[cols.v]), x[cols.s]
        ex = tb.ee[u, 0] + s * (tb.ee[v, 0] - tb.ee[u, 0])
        ey = tb.ee[u, 1] + s * (tb.ee[v, 1] - tb.ee[u, 1])
        ez = tb.ee[u, 2] + s * (tb.ee[v, 2] - tb.ee[u, 2])
    for h in range(hands.shape[0]):
        c = hands[h]
        goal = int(x[c + 3])
        phase = int(x[c + 4])
        timer = x[c + 5] - dt
        gi = min(max(goal, 0), n_cans - 1)
        gone = phase == Phase.REACH and not x[cans0 + gi] > 0.5
        restart = phase == Phase.IDLE and timer <= 0
        if gone or restart:
            n_rem = 0
            for g in range(n_cans):
                if x[cans0 + g] > 0.5:
                    n_rem += 1
            goal = -1
            if n_rem > 0:
                rank = min(int(math.floor(picks[h] * n_rem)), n_rem - 1)
                for g in range(n_cans):
                    if x[cans0 + g] > 0.5:
                        if rank == 0:
                            goal = g
                            break
                        rank -= 1
        if restart:
            phase = Phase.REACH
        no_goal = goal < 0
        if phase == Phase.REACH and no_goal:
            phase = Phase.IDLE
        gi = min(max(goal, 0), n_cans - 1)
        if phase == Phase.CARRY:
            tx, ty, tz = dropoffs[h, 0], dropoffs[h, 1], dropoffs[h, 2]
        else:
            tx, ty, tz = goal_points[gi, 0], goal_points[gi, 1], goal_points[gi, 2]
        px, py, pz = x[c], x[c + 1], x[c + 2]
        factor = 1.0
        if prm.react and phase == Phase.REACH and not no_goal:
            factor = _reaction_factor(px, py, pz, tx, ty, tz, ex, ey, ez,
                                      x[cols.speed] > 1e-3, prm)
        if (phase == Phase.REACH or phase == Phase.CARRY) and factor > 0.0:
            dx, dy, dz = tx - px, ty - py, tz - pz
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            stride = min(prm.stride * factor, dist)
            norm = max(dist, 1e-12)
            px += dx / norm * stride + noise[h, 0]
            py += dy / norm * stride + noise[h, 1]
            pz += dz / norm * stride + noise[h, 2]
        left = math.sqrt((tx - px) ** 2 + (ty - py) ** 2 + (tz - pz) ** 2)
        grasp = phase == Phase.REACH and left <= prm.d_g and not no_goal
        if grasp:
            x[cans0 + goal] = 0.0
            phase = Phase.GRASP
            timer = prm.linger
        carry = phase == Phase.GRASP and timer <= 0 and not grasp
        if carry:
            phase = Phase.CARRY
        if phase == Phase.CARRY and left <= prm.dropoff_tolerance and not carry:
            phase = Phase.IDLE
            timer = prm.drop_pause
        x[c], x[c + 1], x[c + 2] = px, py, pz
        x[c + 3] = goal
        x[c + 4] = phase
        x[c + 5] = timer


@njit(cache=True, nogil=True, inline="always")
def _replay_hands(x, cols, hands, replay, t):
    """Every hand of state row x at step t of the known future (`StepTables.replay`): the
    recorded hand point, goal, phase and timer, and the can taken in that step, if it is
    still on the table. Past the recording the hands stand at its last point."""
    cans0 = cols.cans0
    last = replay.shape[1] - 1
    for h in range(hands.shape[0]):
        c = hands[h]
        r = replay[h, min(t, last)]
        x[c], x[c + 1], x[c + 2] = r[0], r[1], r[2]
        x[c + 3] = r[3]
        x[c + 4] = r[4]
        x[c + 5] = r[5]
        g = int(r[6])
        if t <= last and g >= 0 and x[cans0 + g] > 0.5:
            x[cans0 + g] = 0.0


@njit(cache=True, nogil=True, inline="always")
def _observe(x, cols, hands, ee, obs_mult, grid):
    """Observation code of state row x: the end-effector and hand cells on the grid and the
    remaining cans, hashed with obs_mult (int64 arithmetic wraps: a multiplicative hash)."""
    u = int(x[cols.u])
    v = int(x[cols.v])
    s = x[cols.s]
    code = np.int64(0)
    for j in range(3):
        e = ee[u, j] + s * (ee[v, j] - ee[u, j])
        code += np.int64(math.floor(e / grid)) * obs_mult[j]
    n_hands = hands.shape[0]
    for h in range(n_hands):
        for j in range(3):
            code += np.int64(math.floor(x[hands[h] + j] / grid)) * obs_mult[3 + 3 * h + j]
    for g in range(cols.n_cans):
        if x[cols.cans0 + g] > 0.5:
            code += obs_mult[3 + 3 * n_hands + g]
    return code


@njit(cache=True, nogil=True)
def observe(states, cols, hands, ee, obs_mult, grid):
    """Observation codes of every row (_observe); cols: a STATE_COLS record."""
    c = cols[0]
    out = np.empty(states.shape[0], dtype=np.int64)
    for i in range(states.shape[0]):
        out[i] = _observe(states[i], c, hands, ee, obs_mult, grid)
    return out


@njit(cache=True, nogil=True, inline="always")
def _cannot_stop(after, scratch, cols, hands, tb, prm):
    """Would the arm of row `after`, braking from there, pass within D_hum + stopping margin
    of a hand before it stands (the hands held where they are)? The brake's own path, up to
    stop_steps steps; `scratch` is a row to work in."""
    scratch[:] = after
    heading = int(after[cols.heading])
    for _ in range(prm.stop_steps):
        if not scratch[cols.speed] > 0:
            return False
        _move_arm(scratch, heading, False, cols, _paths(tb), prm, 0.0)
        if (_clearance(scratch, cols, hands, tb.sphere_c, tb.sphere_r, prm.hand_radius)
                < prm.stop_d_hum):
            return True
    return False


def step(states, actions, noise, picks, cols, hands, tables: StepTables, params):
    """The model's step for every row: (next states, rewards, observations, terminal,
    blocked). See HrcModel.step for the model; this is its one implementation.

    cols: a STATE_COLS record, hands: the hands' first columns, params: a STEP_PARAMS record.
    Per row: R_t; a move toward a can that is gone (or SB) brakes and pays R_SB; the arm moves
    (_move_arm), then the hands (_step_hands: the robot wins a can both reach in the same
    step). A move the shield forbids becomes SB, re-stepped from where the arm was with the
    hands as they moved and the cans the move took put back (`blocked`):
      - an approach: a move that ends within D_far of a hand and nearer it than the arm is now
        (`shield_relative`: nearer than braking would leave it);
      - a move while the arm is (or ends) within D_hum + shield_band of a hand, unless
        braking would leave the hand touching the standing arm (clearance at most
        contact_margin + touch_margin) (`shield_relative`: also an approach that ends no
        nearer than braking, there; `shield_band_escape`: a move that stays outside D_hum
        and backs away is let through);
      - `shield_stopping`: a move from whose new speed the brake's own path would pass
        within D_hum + stopping margin of a hand (_cannot_stop), tested on rows whose brake
        path (in the fastest joint, at up to reach_per_radian m of arm motion per radian)
        could reach it.
    Then R_hum for a moving arm within D_hum of a hand and for a hand touching the standing
    arm (clearance below the contact margin), R_obs within D_obs of the table or a can, and
    the observation (_observe).
    """
    return _step(states, actions, noise, picks, cols, hands, params, *tables)


@njit(cache=True, nogil=True, inline="always")
def _ssm_cap(x, goal, valid, cols, hands, tb, prm):
    """The largest path speed (fraction of full speed) at which the world's speed and
    separation monitor lets the arm of state row x move on (hrc_sim.safety, ISO/TS 15066):
    for each covering sphere and hand, S_p(sigma) = c + b sigma + a sigma^2 <= d with c =
    K (T_r + T_j) + Z, b = K T_s1 + v_r (T_r + T_j / 2), a = v_r T_s1 / 2, v_r the sphere's
    speed toward the hand at full speed along the edge it moves on. Nearer than c, on the jerk
    ramps (T_s = 2 sqrt(sigma T_s1 T_j)), the arm creeps: K (T_r + T_s) + Z <= d, its own
    speed neglected; 0 within the protective distance at rest, K T_r + Z."""
    nodes, vmax = tb.nodes, tb.vmax
    u = int(x[cols.u])
    v = int(x[cols.v])
    s = x[cols.s]
    a, b = u, v
    if u == v:
        if not valid:
            return 1.0
        g = min(max(goal, 0), tb.next_hop.shape[0] - 1)
        nh = tb.next_hop[g, u]
        if nh < 0:
            return 1.0
        b = nh
    t_edge = max(_edge_time(nodes, vmax, a, b), 1e-9)
    c0 = prm.ssm_k * (prm.ssm_tr + prm.ssm_tj) + prm.ssm_z
    at_rest = prm.ssm_k * prm.ssm_tr + prm.ssm_z
    sphere_c, sphere_r = tb.sphere_c, tb.sphere_r
    best = 1.0
    for p in range(sphere_r.shape[0]):
        cx = sphere_c[u, p, 0] + s * (sphere_c[v, p, 0] - sphere_c[u, p, 0])
        cy = sphere_c[u, p, 1] + s * (sphere_c[v, p, 1] - sphere_c[u, p, 1])
        cz = sphere_c[u, p, 2] + s * (sphere_c[v, p, 2] - sphere_c[u, p, 2])
        vx = (sphere_c[b, p, 0] - sphere_c[a, p, 0]) / t_edge
        vy = (sphere_c[b, p, 1] - sphere_c[a, p, 1]) / t_edge
        vz = (sphere_c[b, p, 2] - sphere_c[a, p, 2]) / t_edge
        for h in range(hands.shape[0]):
            c = hands[h]
            wx, wy, wz = x[c] - cx, x[c + 1] - cy, x[c + 2] - cz
            dist = math.sqrt(wx * wx + wy * wy + wz * wz)
            d = dist - sphere_r[p] - prm.hand_radius
            room = d - c0
            if room <= 0.0:
                if d <= at_rest:
                    return 0.0
                ramp = (d - at_rest) / (2.0 * max(prm.ssm_k, 1e-9))
                sig = ramp * ramp / max(prm.ssm_ts1 * prm.ssm_tj, 1e-12)
                if sig < best:
                    best = sig
                continue
            vr = max((vx * wx + vy * wy + vz * wz) / max(dist, 1e-9), 0.0)
            bq = prm.ssm_k * prm.ssm_ts1 + vr * (prm.ssm_tr + 0.5 * prm.ssm_tj)
            aq = 0.5 * vr * prm.ssm_ts1
            sig = 2.0 * room / (bq + math.sqrt(bq * bq + 4.0 * aq * room))
            if sig < best:
                best = sig
    return best


@njit(cache=True, nogil=True)
def _step(states, actions, noise, picks, cols_rec, hands, params, *tables):
    cols = cols_rec[0]
    prm = params[0]
    tb = StepTables(*tables)
    paths = _paths(tb)
    k, width = states.shape
    n_hands = hands.shape[0]
    n_cans = cols.n_cans
    n_targets = tb.dist.shape[0]
    cans0 = cols.cans0
    sphere_c, sphere_r = tb.sphere_c, tb.sphere_r
    out = states.copy()
    rewards = np.empty(k)
    obs = np.empty(k, dtype=np.int64)
    terminal = np.empty(k, dtype=np.bool_)
    blocked = np.zeros(k, dtype=np.bool_)
    took = np.zeros(n_cans, dtype=np.bool_)
    braked = np.empty(width)
    scratch = np.empty(width)
    band = prm.d_hum + prm.shield_band
    for i in range(k):
        x = out[i]
        a = actions[i]
        goal = min(a, n_targets - 1)
        valid = (a < n_cans and states[i, cans0 + min(a, n_cans - 1)] > 0.5) or (
            prm.home_action >= 0 and a == prm.home_action)
        reward = prm.r_t
        if not valid:
            reward += prm.r_sb
        cap = 1.0
        if prm.ssm and n_hands:
            cap = _ssm_cap(states[i], goal, valid, cols, hands, tb, prm)
        moved, r_arm = _move_arm(x, goal, valid, cols, paths, prm, prm.r_goal, cap)
        reward += r_arm
        for g in range(n_cans):     # the cans this move took, before the hands move
            took[g] = states[i, cans0 + g] > 0.5 and x[cans0 + g] < 0.5
        r_person = 0.0
        if n_hands:
            before = 0
            for g in range(n_cans):
                before += x[cans0 + g] > 0.5
            if tb.replay.shape[1] > 0:
                _replay_hands(x, cols, hands, tb.replay, int(states[i, cols.step]) + 1)
            else:
                _step_hands(x, noise[i], picks[i], cols, hands, tb, prm)
            for g in range(n_cans):     # the cans the hands took this step
                before -= x[cans0 + g] > 0.5
            r_person = prm.r_person * before
            reward += r_person
            clear = _clearance(x, cols, hands, sphere_c, sphere_r, prm.hand_radius)
            now = _clearance(states[i], cols, hands, sphere_c, sphere_r, prm.hand_radius)
            approach = moved and clear < prm.d_far and (prm.shield_relative or clear < now)
            close = moved and not approach and min(now, clear) < band
            cand_stop = False
            if prm.shield_stopping:
                f = x[cols.speed]
                path = prm.vmax_max * prm.dt * (f * f / (2.0 * prm.dv) + f)
                cand_stop = moved and f > 0 and clear < prm.stop_d_hum + prm.reach_per_radian * path
            if approach or close or cand_stop:
                # The same step braking: the arm from where it was, the hands as they
                # moved, the cans the move took put back.
                scratch[:] = states[i]
                sub_moved, r_sub = _move_arm(scratch, goal, False, cols, paths, prm, prm.r_goal)
                braked[:] = x
                braked[cols.u] = scratch[cols.u]
                braked[cols.v] = scratch[cols.v]
                braked[cols.s] = scratch[cols.s]
                braked[cols.speed] = scratch[cols.speed]
                braked[cols.heading] = scratch[cols.heading]
                for g in range(n_cans):
                    if took[g]:
                        braked[cans0 + g] = 1.0
                braked_clear = _clearance(braked, cols, hands, sphere_c, sphere_r,
                                          prm.hand_radius)
                appr = approach
                close_r = close
                if prm.shield_relative:
                    near = min(now, clear) < band
                    close_r = close or (appr and clear >= braked_clear and near)
                    appr = appr and clear < braked_clear
                    away = (clear >= prm.d_hum and now >= prm.d_hum and clear > now
                            and clear > braked_clear)
                    if prm.shield_band_escape:
                        close_r = close_r and not away
                block = appr or (close_r and braked_clear > prm.contact_margin + prm.touch_margin)
                if prm.shield_stopping and cand_stop and not block:
                    block = _cannot_stop(x, scratch, cols, hands, tb, prm)
                if block:
                    x[:] = braked
                    reward = prm.r_t + prm.r_sb + r_sub + r_person
                    moved = sub_moved
                    clear = braked_clear
                    blocked[i] = True
            if (moved and clear < prm.d_hum) or clear < prm.contact_margin:
                reward += prm.r_hum
        u = int(x[cols.u])
        v = int(x[cols.v])
        s = x[cols.s]
        obstacle = tb.clearance[u]
        if s > 0 and tb.clearance[v] < obstacle:
            obstacle = tb.clearance[v]
        if obstacle < prm.d_obs:
            reward += prm.r_obs
        x[cols.step] += 1
        rewards[i] = reward
        obs[i] = _observe(x, cols, hands, tb.ee, tb.obs_mult, prm.obs_grid)
        left = False
        for g in range(n_cans):
            left = left or x[cans0 + g] > 0.5
        terminal[i] = not left
    return out, rewards, obs, terminal, blocked
