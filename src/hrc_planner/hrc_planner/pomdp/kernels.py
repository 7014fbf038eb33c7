"""Compiled inner loops of the HRC model (numba): the arm's step along the roadmap and its
clearance to the hands.

A DESPOT trial steps a few hundred scenario rows at a time, through a handful of roadmap
hops each; as numpy expressions over (rows, hops) that cost tens of small array operations
per call, and the search spent half its time there (cProfile, hrc_planner's README). A loop
per row does the same arithmetic without the temporaries. The functions take plain arrays
and scalars so that HrcModel stays the one description of the model; they are compiled on
first use and cached next to this file (NUMBA_CACHE_DIR moves the cache).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def hand_clearance(u, v, s, sphere_c, sphere_r, hands, hand_radius):
    """Clearance (m) between the arm's covering spheres and the nearest hand, per row.

    u, v, s: (K,) the arm's place on edge u -> v; sphere_c (N, P, 3), sphere_r (P,) the
    spheres of every roadmap node; hands (K, H, 3). inf with no hands.
    """
    k = u.shape[0]
    n_spheres = sphere_r.shape[0]
    n_hands = hands.shape[1]
    out = np.empty(k)
    for i in range(k):
        a, b, t = u[i], v[i], s[i]
        best = np.inf
        for p in range(n_spheres):
            cx = sphere_c[a, p, 0] + t * (sphere_c[b, p, 0] - sphere_c[a, p, 0])
            cy = sphere_c[a, p, 1] + t * (sphere_c[b, p, 1] - sphere_c[a, p, 1])
            cz = sphere_c[a, p, 2] + t * (sphere_c[b, p, 2] - sphere_c[a, p, 2])
            for h in range(n_hands):
                dx = cx - hands[i, h, 0]
                dy = cy - hands[i, h, 1]
                dz = cz - hands[i, h, 2]
                d = math.sqrt(dx * dx + dy * dy + dz * dz) - sphere_r[p]
                if d < best:
                    best = d
        out[i] = best - hand_radius
    return out


@njit(cache=True, nogil=True)
def _edge_time(nodes, vmax, a, b):
    t = 0.0
    for j in range(nodes.shape[1]):
        tj = abs(nodes[b, j] - nodes[a, j]) / vmax[j]
        if tj > t:
            t = tj
    return t


@njit(cache=True, nogil=True)
def move_arm(states, goal, valid_goal, rewards, nodes, vmax, dist, next_hop, goal_nodes,
             node_goal, cols, dv, dt, max_hops, goal_reward):
    """One control step of the arm for every row of `states`, in place (see
    HrcModel._move_arm for the rules); returns which rows moved.

    cols: (U, V, S, SPEED, HEADING, first can column). Taking a can clears its flag and adds
    goal_reward to that row's reward.
    """
    col_u, col_v, col_s, col_f, col_h, cans0 = cols[0], cols[1], cols[2], cols[3], cols[4], cols[5]
    n_targets = dist.shape[0]
    n_joints = nodes.shape[1]
    k = states.shape[0]
    moved = np.zeros(k, dtype=np.bool_)
    rate = dv / dt
    for i in range(k):
        u = int(states[i, col_u])
        v = int(states[i, col_v])
        s = states[i, col_s]
        f = states[i, col_f]
        heading = int(states[i, col_h])
        g = goal[i]
        valid = valid_goal[i]
        # Which path to follow this step, and the new speed.
        g_safe = min(max(g, 0), n_targets - 1)
        w = 0.0
        for j in range(n_joints):
            w += (nodes[v, j] - nodes[u, j]) ** 2
        w = math.sqrt(w)
        fwd = (1.0 - s) * w + dist[g_safe, v]
        back = s * w + dist[g_safe, u]
        turn = valid and (v != u) and back < fwd
        go = valid and ((not turn) or f <= dv + 1e-9)
        path_goal = g if go else heading
        if go:
            f_new = min(1.0, dv if turn else f + dv)
        else:
            f_new = max(0.0, f - dv)
        if f_new < 1e-9:
            f_new = 0.0          # no creeping on rounding residue
        f_start = f
        if go and turn:
            u, v = v, u
            s = 1.0 - s
            f_start = 0.0
        # Seconds of limit-speed motion: ramp from f_start to f_new at the acceleration
        # limit, then hold f_new for the rest of the step (trapezoidal speed profile).
        t_ramp = min(abs(f_new - f_start) / rate, dt) if math.isfinite(rate) else 0.0
        budget = 0.5 * (f_start + f_new) * t_ramp + f_new * (dt - t_ramp)
        active = budget > 1e-12 and path_goal >= 0
        if not active:
            budget = 0.0
            if not go:
                f_new = 0.0
        u0, v0, s0 = u, v, s
        pg = min(max(path_goal, 0), n_targets - 1)
        for _ in range(max_hops):
            if not active:
                break
            if u == v:
                if u == goal_nodes[pg]:
                    active = False
                else:
                    nh = next_hop[pg, u]
                    if nh < 0:
                        active = False
                    else:
                        v = nh
                        s = 0.0
            if not active:
                break
            t_edge = max(_edge_time(nodes, vmax, u, v), 1e-9)
            left = (1.0 - s) * t_edge
            if budget >= left:
                budget -= left
                u = v
                s = 0.0
                # Passing the grasp node of a remaining can takes that can.
                ng = node_goal[u]
                if ng >= 0 and states[i, cans0 + ng] > 0.5:
                    states[i, cans0 + ng] = 0.0
                    rewards[i] += goal_reward
            else:
                s += budget / t_edge
                budget = 0.0
            if not budget > 1e-12:
                break
        for j in range(n_joints):
            start = nodes[u0, j] + s0 * (nodes[v0, j] - nodes[u0, j])
            end = nodes[u, j] + s * (nodes[v, j] - nodes[u, j])
            if abs(end - start) > 1e-9:
                moved[i] = True
                break
        states[i, col_u] = u
        states[i, col_v] = v
        states[i, col_s] = s
        # An arm that reached its goal node or a dead end is at rest there.
        states[i, col_f] = f_new if moved[i] else 0.0
        states[i, col_h] = g if go else heading
    return moved


@njit(cache=True, nogil=True)
def steps_to_goals(u, v, s, f, time_to_goal, nodes, vmax, dt, dv, with_ramp):
    """(K, G) control steps to each can along its cached roadmap path from the arm's place.

    time_to_goal (G, N): seconds from each node at full speed. With `with_ramp` the steps lost
    ramping up to full speed from path speed f are added, and a can whose path turns back on
    the current edge first needs the arm to stop (HrcModel.arrival_steps).
    """
    k = u.shape[0]
    n_goals = time_to_goal.shape[0]
    out = np.empty((k, n_goals))
    for i in range(k):
        a, b, t = u[i], v[i], s[i]
        w = _edge_time(nodes, vmax, a, b)
        ramp_ahead = 0.0
        ramp_turn = 0.0
        if with_ramp:
            ramp_ahead = math.ceil(0.5 * (1.0 - f[i]) / dv - 1e-9)
            ramp_turn = math.ceil(f[i] / dv + 0.5 / dv - 1e-9)
        for g in range(n_goals):
            via_u = time_to_goal[g, a] + t * w
            via_v = time_to_goal[g, b] + (1.0 - t) * w
            steps = math.ceil(min(via_u, via_v) / dt - 1e-9)
            if with_ramp:
                steps += ramp_turn if (a != b and via_u < via_v) else ramp_ahead
            out[i, g] = steps
    return out


@njit(cache=True, nogil=True)
def race_value(steps, remaining, heading, commit, goals, reaching, hands, goal_points, goal_to_goal,
               d_g, stride, hold_steps, discount, goal_reward, time_reward, cans_ahead):
    """Value of the rollout policy's plan per row (HrcModel.race_value has the rules).

    steps (K, G): arrival steps at each can; remaining (K, G) the cans on the table; heading (K,) the can
    the arm heads for; goals, reaching (K, H) each hand's goal and whether it reaches for it;
    hands (K, H, 3); goal_to_goal (G, G) steps between grasp nodes.
    """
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


# Phases of a hand, as in hrc_sim's human (HrcModel's REACH, GRASP, CARRY, IDLE).
_REACH, _GRASP, _CARRY, _IDLE = 0, 1, 2, 3


@njit(cache=True, nogil=True)
def step_humans(states, noise, picks, hand_cols, cans0, n_cans, goal_points, dropoffs, stride,
                dt, d_g, linger, drop_pause):
    """One control step of every hand for every row of `states`, in place (HrcModel._step_human
    has the rules).

    noise (K, H, 3): each hand's displacement noise this step; picks (K, H): a uniform for
    choosing the next can; hand_cols (H,): the first state column of each hand (x, y, z, goal,
    phase, timer); stride: the hand's path per step.
    """
    k = states.shape[0]
    n_hands = hand_cols.shape[0]
    for i in range(k):
        for h in range(n_hands):
            c = hand_cols[h]
            goal = int(states[i, c + 3])
            phase = int(states[i, c + 4])
            timer = states[i, c + 5] - dt
            gi = min(max(goal, 0), n_cans - 1)
            # Reaching for a can that is gone, or idle after a drop-off with the pause over:
            # pick a remaining can uniformly.
            gone = phase == _REACH and not states[i, cans0 + gi] > 0.5
            restart = phase == _IDLE and timer <= 0
            if gone or restart:
                n_rem = 0
                for g in range(n_cans):
                    if states[i, cans0 + g] > 0.5:
                        n_rem += 1
                goal = -1
                if n_rem > 0:
                    rank = min(int(math.floor(picks[i, h] * n_rem)), n_rem - 1)
                    for g in range(n_cans):
                        if states[i, cans0 + g] > 0.5:
                            if rank == 0:
                                goal = g
                                break
                            rank -= 1
            if restart:
                phase = _REACH
            no_goal = goal < 0
            if phase == _REACH and no_goal:
                phase = _IDLE
            gi = min(max(goal, 0), n_cans - 1)
            if phase == _CARRY:
                tx, ty, tz = dropoffs[h, 0], dropoffs[h, 1], dropoffs[h, 2]
            else:
                tx, ty, tz = goal_points[gi, 0], goal_points[gi, 1], goal_points[gi, 2]
            x, y, z = states[i, c], states[i, c + 1], states[i, c + 2]
            if phase == _REACH or phase == _CARRY:
                dx, dy, dz = tx - x, ty - y, tz - z
                dist = math.sqrt(dx * dx + dy * dy + dz * dz)
                step = min(stride, dist)
                norm = max(dist, 1e-12)
                x += dx / norm * step + noise[i, h, 0]
                y += dy / norm * step + noise[i, h, 1]
                z += dz / norm * step + noise[i, h, 2]
            left = math.sqrt((tx - x) ** 2 + (ty - y) ** 2 + (tz - z) ** 2)
            grasp = phase == _REACH and left <= d_g and not no_goal
            if grasp:
                states[i, cans0 + goal] = 0.0
                phase = _GRASP
                timer = linger
            carry = phase == _GRASP and timer <= 0 and not grasp
            if carry:
                phase = _CARRY
            if phase == _CARRY and left <= 0.02 and not carry:
                phase = _IDLE
                timer = drop_pause
            states[i, c], states[i, c + 1], states[i, c + 2] = x, y, z
            states[i, c + 3] = goal
            states[i, c + 4] = phase
            states[i, c + 5] = timer
