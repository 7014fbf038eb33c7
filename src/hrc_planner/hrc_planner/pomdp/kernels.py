"""The HRC model's step, clearance, arrival times and leaf value, compiled (numba).

A DESPOT trial steps a few hundred scenario rows at a time, through a handful of roadmap
hops each; as numpy expressions over (rows, hops) that cost tens of small array operations
per call, and the search spent most of its time in that overhead (cProfile, hrc_planner's
README). A loop per row does the same arithmetic without the temporaries. The functions take
plain arrays and scalars; HrcModel owns the state layout and the parameters and calls them.
They are compiled on first use and cached next to this file (NUMBA_CACHE_DIR moves the
cache).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _edge_time(nodes, vmax, a, b):
    t = 0.0
    for j in range(nodes.shape[1]):
        tj = abs(nodes[b, j] - nodes[a, j]) / vmax[j]
        if tj > t:
            t = tj
    return t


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


# -- the generative model's step -------------------------------------------------------------
# State columns the step needs (HrcModel.step passes them in this order as `cols`).
C_U, C_V, C_S, C_SPEED, C_HEADING, C_CANS0, C_STEP = 0, 1, 2, 3, 4, 5, 6
# Scalars of the step (HrcModel._step_params builds the float64 array in this order).
(P_DT, P_DV, P_R_GOAL, P_R_OBS, P_R_HUM, P_R_SB, P_R_T, P_D_G, P_D_OBS, P_D_HUM, P_D_FAR,
 P_HAND_RADIUS, P_CONTACT, P_STOP_D_HUM, P_STRIDE, P_LINGER, P_DROP_PAUSE, P_GRID,
 P_VMAX_MAX) = range(19)
# Phases of a hand, as in hrc_sim's human (HrcModel's REACH, GRASP, CARRY, IDLE).
_REACH, _GRASP, _CARRY, _IDLE = 0, 1, 2, 3


@njit(cache=True, nogil=True)
def _move_arm(x, goal, valid, cols, nodes, vmax, dist, next_hop, goal_nodes, node_goal, dv, dt,
              max_hops, goal_reward):
    """One control step of the arm of state row x, in place; returns (moved, reward).

    The arm has a path speed f (a fraction of the joint speed limits) that changes by at most
    dv per step: moving toward a valid target accelerates along its cached path, SB (or
    moving toward a can that is gone, `valid` False) decelerates along the path of the target
    it was heading for, and turning back on an edge first brakes to (near) rest. So a brake
    is not instant, as on the real arm. At a node the arm hops to the next node toward its
    target (at most max_hops per step); passing the grasp node of a remaining can takes it
    (reward goal_reward).
    """
    n_targets = dist.shape[0]
    n_joints = nodes.shape[1]
    cans0 = cols[C_CANS0]
    reward = 0.0
    u = int(x[cols[C_U]])
    v = int(x[cols[C_V]])
    s = x[cols[C_S]]
    f = x[cols[C_SPEED]]
    heading = int(x[cols[C_HEADING]])
    g_safe = min(max(goal, 0), n_targets - 1)
    w = 0.0
    for j in range(n_joints):
        w += (nodes[v, j] - nodes[u, j]) ** 2
    w = math.sqrt(w)
    fwd = (1.0 - s) * w + dist[g_safe, v]
    back = s * w + dist[g_safe, u]
    turn = valid and (v != u) and back < fwd
    go = valid and ((not turn) or f <= dv + 1e-9)
    path_goal = goal if go else heading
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
    # Seconds of limit-speed motion: ramp from f_start to f_new at the acceleration limit,
    # then hold f_new for the rest of the step (exact for a trapezoidal speed profile).
    rate = dv / dt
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
                break
            nh = next_hop[pg, u]
            if nh < 0:
                break
            v = nh
            s = 0.0
        t_edge = max(_edge_time(nodes, vmax, u, v), 1e-9)
        left = (1.0 - s) * t_edge
        if budget >= left:
            budget -= left
            u = v
            s = 0.0
            ng = node_goal[u]
            if ng >= 0 and x[cans0 + ng] > 0.5:
                x[cans0 + ng] = 0.0
                reward += goal_reward
        else:
            s += budget / t_edge
            budget = 0.0
        active = budget > 1e-12
    moved = False
    for j in range(n_joints):
        start = nodes[u0, j] + s0 * (nodes[v0, j] - nodes[u0, j])
        end = nodes[u, j] + s * (nodes[v, j] - nodes[u, j])
        if abs(end - start) > 1e-9:
            moved = True
            break
    x[cols[C_U]] = u
    x[cols[C_V]] = v
    x[cols[C_S]] = s
    # An arm that reached its target node or a dead end is at rest there.
    x[cols[C_SPEED]] = f_new if moved else 0.0
    x[cols[C_HEADING]] = goal if go else heading
    return moved, reward


@njit(cache=True, nogil=True)
def _clearance(x, cols, human_cols, sphere_c, sphere_r, hand_radius):
    """Clearance (m) of state row x's arm to its nearest hand (inf with no hands): the
    roadmap nodes' covering spheres (sphere_c (N, P, 3), sphere_r (P,)) interpolated along
    the arm's edge, against each hand's point, less the hand radius."""
    a = int(x[cols[C_U]])
    b = int(x[cols[C_V]])
    t = x[cols[C_S]]
    best = np.inf
    for p in range(sphere_r.shape[0]):
        cx = sphere_c[a, p, 0] + t * (sphere_c[b, p, 0] - sphere_c[a, p, 0])
        cy = sphere_c[a, p, 1] + t * (sphere_c[b, p, 1] - sphere_c[a, p, 1])
        cz = sphere_c[a, p, 2] + t * (sphere_c[b, p, 2] - sphere_c[a, p, 2])
        for h in range(human_cols.shape[0]):
            c = human_cols[h]
            dx = cx - x[c]
            dy = cy - x[c + 1]
            dz = cz - x[c + 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz) - sphere_r[p]
            if d < best:
                best = d
    return best - hand_radius


@njit(cache=True, nogil=True)
def hand_clearance(states, cols, human_cols, sphere_c, sphere_r, hand_radius):
    """Clearance (m) of every row's arm to the nearest of the hands whose first state columns
    are human_cols (_clearance)."""
    out = np.empty(states.shape[0])
    for i in range(states.shape[0]):
        out[i] = _clearance(states[i], cols, human_cols, sphere_c, sphere_r, hand_radius)
    return out


@njit(cache=True, nogil=True)
def _step_hands(x, noise, picks, cols, human_cols, n_cans, goal_points, dropoffs, prm):
    """Every hand of state row x, one step, in place (hrc_sim's human model).

    A hand reaches for its goal in a straight line at its speed (prm[P_STRIDE] per step) with
    the displacement noise[h], takes the can on arrival within D_g and lingers, carries it to
    its drop-off and pauses there, then picks a remaining can uniformly (with picks[h]); so
    does a hand whose can is taken from under it.
    """
    cans0 = cols[C_CANS0]
    dt = prm[P_DT]
    for h in range(human_cols.shape[0]):
        c = human_cols[h]
        goal = int(x[c + 3])
        phase = int(x[c + 4])
        timer = x[c + 5] - dt
        gi = min(max(goal, 0), n_cans - 1)
        gone = phase == _REACH and not x[cans0 + gi] > 0.5
        restart = phase == _IDLE and timer <= 0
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
            phase = _REACH
        no_goal = goal < 0
        if phase == _REACH and no_goal:
            phase = _IDLE
        gi = min(max(goal, 0), n_cans - 1)
        if phase == _CARRY:
            tx, ty, tz = dropoffs[h, 0], dropoffs[h, 1], dropoffs[h, 2]
        else:
            tx, ty, tz = goal_points[gi, 0], goal_points[gi, 1], goal_points[gi, 2]
        px, py, pz = x[c], x[c + 1], x[c + 2]
        if phase == _REACH or phase == _CARRY:
            dx, dy, dz = tx - px, ty - py, tz - pz
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            stride = min(prm[P_STRIDE], dist)
            norm = max(dist, 1e-12)
            px += dx / norm * stride + noise[h, 0]
            py += dy / norm * stride + noise[h, 1]
            pz += dz / norm * stride + noise[h, 2]
        left = math.sqrt((tx - px) ** 2 + (ty - py) ** 2 + (tz - pz) ** 2)
        grasp = phase == _REACH and left <= prm[P_D_G] and not no_goal
        if grasp:
            x[cans0 + goal] = 0.0
            phase = _GRASP
            timer = prm[P_LINGER]
        carry = phase == _GRASP and timer <= 0 and not grasp
        if carry:
            phase = _CARRY
        if phase == _CARRY and left <= 0.02 and not carry:
            phase = _IDLE
            timer = prm[P_DROP_PAUSE]
        x[c], x[c + 1], x[c + 2] = px, py, pz
        x[c + 3] = goal
        x[c + 4] = phase
        x[c + 5] = timer


@njit(cache=True, nogil=True)
def _observe(x, cols, human_cols, n_cans, ee, obs_mult, grid):
    """Observation code of state row x: the end-effector and hand cells on the grid and the
    remaining cans, hashed with obs_mult (int64 arithmetic wraps: a multiplicative hash)."""
    u = int(x[cols[C_U]])
    v = int(x[cols[C_V]])
    s = x[cols[C_S]]
    code = np.int64(0)
    for j in range(3):
        e = ee[u, j] + s * (ee[v, j] - ee[u, j])
        code += np.int64(math.floor(e / grid)) * obs_mult[j]
    n_hands = human_cols.shape[0]
    for h in range(n_hands):
        for j in range(3):
            code += np.int64(math.floor(x[human_cols[h] + j] / grid)) * obs_mult[3 + 3 * h + j]
    for g in range(n_cans):
        if x[cols[C_CANS0] + g] > 0.5:
            code += obs_mult[3 + 3 * n_hands + g]
    return code


@njit(cache=True, nogil=True)
def observe(states, cols, human_cols, n_cans, ee, obs_mult, grid):
    """Observation codes of every row (_observe)."""
    out = np.empty(states.shape[0], dtype=np.int64)
    for i in range(states.shape[0]):
        out[i] = _observe(states[i], cols, human_cols, n_cans, ee, obs_mult, grid)
    return out


@njit(cache=True, nogil=True)
def _cannot_stop(after, scratch, cols, human_cols, sphere_c, sphere_r, nodes, vmax, dist,
                 next_hop, goal_nodes, node_goal, stop_steps, max_hops, prm):
    """Would the arm of row `after`, braking from there, pass within D_hum + stopping margin
    of a hand before it stands (the hands held where they are)? The brake's own path, up to
    stop_steps steps; `scratch` is a row to work in."""
    scratch[:] = after
    heading = int(after[cols[C_HEADING]])
    for _ in range(stop_steps):
        if not scratch[cols[C_SPEED]] > 0:
            return False
        _move_arm(scratch, heading, False, cols, nodes, vmax, dist, next_hop, goal_nodes,
                  node_goal, prm[P_DV], prm[P_DT], max_hops, 0.0)
        if _clearance(scratch, cols, human_cols, sphere_c, sphere_r, prm[P_HAND_RADIUS]) < prm[P_STOP_D_HUM]:
            return True
    return False


@njit(cache=True, nogil=True)
def step(states, actions, noise, picks, cols, human_cols, n_cans, home_action, max_hops,
         stop_steps, nodes, vmax, dist, next_hop, goal_nodes, node_goal, ee, sphere_c,
         sphere_r, node_clearance, goal_points, dropoffs, obs_mult, prm, shield, relative,
         band_escape, stopping):
    """The model's step for every row: (next states, rewards, observations, terminal,
    blocked). See HrcModel.step for the model; this is its one implementation.

    Per row: R_t; a move toward a can that is gone (or SB) brakes and pays R_SB; the arm moves
    (_move_arm), then the hands (_step_hands: the robot wins a can both reach in the same
    step). With `shield` a move the shield forbids becomes SB, re-stepped from where the arm
    was with the hands as they moved and the cans the move took put back (`blocked`):
      - an approach: a move that ends within D_far of a hand and nearer it than the arm is now
        (`relative`: nearer than braking would leave it);
      - a move while the arm is (or ends) within D_hum + 3 cm of a hand, unless braking would
        let the hand touch the standing arm (`relative`: also an approach that ends no nearer
        than braking, there; `band_escape`: a move that stays outside D_hum and backs away
        is let through);
      - `stopping`: a move from whose new speed the brake's own path would pass within
        D_hum + stopping margin of a hand (_cannot_stop), tested on rows whose brake path
        (in the tightest joint, at up to 1.2 m of arm motion per radian) could reach it.
    Then R_hum for a moving arm within D_hum of a hand and for a hand touching the standing
    arm (clearance below the contact margin), R_obs within D_obs of the table or a can, and
    the observation: the end-effector and hand cells on the grid and the remaining cans,
    hashed with obs_mult (int64 arithmetic wraps).
    """
    k, width = states.shape
    n_hands = human_cols.shape[0]
    n_targets = dist.shape[0]
    cans0 = cols[C_CANS0]
    out = states.copy()
    rewards = np.empty(k)
    obs = np.empty(k, dtype=np.int64)
    terminal = np.empty(k, dtype=np.bool_)
    blocked = np.zeros(k, dtype=np.bool_)
    took = np.zeros(n_cans, dtype=np.bool_)
    braked = np.empty(width)
    scratch = np.empty(width)
    band = prm[P_D_HUM] + 0.03
    for i in range(k):
        x = out[i]
        a = actions[i]
        goal = min(a, n_targets - 1)
        valid = (a < n_cans and states[i, cans0 + min(a, n_cans - 1)] > 0.5) or (
            home_action >= 0 and a == home_action)
        reward = prm[P_R_T]
        if not valid:
            reward += prm[P_R_SB]
        moved, r_arm = _move_arm(x, goal, valid, cols, nodes, vmax, dist, next_hop,
                                 goal_nodes, node_goal, prm[P_DV], prm[P_DT], max_hops,
                                 prm[P_R_GOAL])
        reward += r_arm
        if shield:      # the cans this move took, before the hands move
            for g in range(n_cans):
                took[g] = states[i, cans0 + g] > 0.5 and x[cans0 + g] < 0.5
        if n_hands:
            _step_hands(x, noise[i], picks[i], cols, human_cols, n_cans, goal_points,
                        dropoffs, prm)
            clear = _clearance(x, cols, human_cols, sphere_c, sphere_r, prm[P_HAND_RADIUS])
            if shield:
                now = _clearance(states[i], cols, human_cols, sphere_c, sphere_r,
                                 prm[P_HAND_RADIUS])
                approach = moved and clear < prm[P_D_FAR] and (relative or clear < now)
                close = moved and not approach and min(now, clear) < band
                cand_stop = False
                if stopping:
                    f = x[cols[C_SPEED]]
                    path = prm[P_VMAX_MAX] * prm[P_DT] * (f * f / (2.0 * prm[P_DV]) + f)
                    cand_stop = moved and f > 0 and clear < prm[P_STOP_D_HUM] + 1.2 * path
                if approach or close or cand_stop:
                    # The same step braking: the arm from where it was, the hands as they
                    # moved, the cans the move took put back.
                    scratch[:] = states[i]
                    sub_moved, r_sub = _move_arm(scratch, goal, False, cols, nodes, vmax, dist,
                                                 next_hop, goal_nodes, node_goal, prm[P_DV],
                                                 prm[P_DT], max_hops, prm[P_R_GOAL])
                    braked[:] = x
                    for c in range(C_HEADING + 1):
                        braked[cols[c]] = scratch[cols[c]]
                    for g in range(n_cans):
                        if took[g]:
                            braked[cans0 + g] = 1.0
                    braked_clear = _clearance(braked, cols, human_cols, sphere_c, sphere_r,
                                              prm[P_HAND_RADIUS])
                    appr = approach
                    close_r = close
                    if relative:
                        near = min(now, clear) < band
                        close_r = close or (appr and clear >= braked_clear and near)
                        appr = appr and clear < braked_clear
                        away = (clear >= prm[P_D_HUM] and now >= prm[P_D_HUM] and clear > now
                                and clear > braked_clear)
                        if band_escape:
                            close_r = close_r and not away
                    block = appr or (close_r and braked_clear > prm[P_CONTACT] + 0.03)
                    if stopping and cand_stop and not block:
                        block = _cannot_stop(x, scratch, cols, human_cols, sphere_c, sphere_r,
                                             nodes, vmax, dist, next_hop, goal_nodes,
                                             node_goal, stop_steps, max_hops, prm)
                    if block:
                        x[:] = braked
                        reward = prm[P_R_T] + prm[P_R_SB] + r_sub
                        moved = sub_moved
                        clear = braked_clear
                        blocked[i] = True
            if (moved and clear < prm[P_D_HUM]) or clear < prm[P_CONTACT]:
                reward += prm[P_R_HUM]
        u = int(x[cols[C_U]])
        v = int(x[cols[C_V]])
        s = x[cols[C_S]]
        obstacle = node_clearance[u]
        if s > 0 and node_clearance[v] < obstacle:
            obstacle = node_clearance[v]
        if obstacle < prm[P_D_OBS]:
            reward += prm[P_R_OBS]
        x[cols[C_STEP]] += 1
        rewards[i] = reward
        obs[i] = _observe(x, cols, human_cols, n_cans, ee, obs_mult, prm[P_GRID])
        left = False
        for g in range(n_cans):
            left = left or x[cans0 + g] > 0.5
        terminal[i] = not left
    return out, rewards, obs, terminal, blocked
