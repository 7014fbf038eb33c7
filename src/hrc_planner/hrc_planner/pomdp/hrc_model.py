"""The table-clearing POMDP of the paper (section III-B/C) as a batched DESPOT model.

Everything is vectorized over the K scenarios of a belief node: one `step` call advances the
arm, every human and the set of remaining cans for all scenarios with a few numpy operations.

State (one float64 row per scenario, see `StateLayout`): the arm's place on the roadmap
(it last left node u for node v and has covered the fraction s of that edge; u == v, s == 0
at a node), per human the hand position, the hidden goal (a can index), a phase (reach,
grasp, carry, idle, as in hrc_sim's human) and a phase timer, then one 0/1 flag per can
still on the table, and the step count.

Actions: 0 .. G-1 "move one control step toward can g along the cached roadmap path" (the
paper's "choose a goal and move toward it"), G is SB, the sudden brake that keeps the arm
still. Moving toward a can that is gone brakes (and pays R_SB), so the search learns to avoid
it. Observations (noise-free, as in the paper): the end-effector position and every hand
position on a grid, plus which cans remain, hashed to one int64 code.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hrc_planner.pomdp import rng as prng

REACH, GRASP, CARRY, IDLE = 0, 1, 2, 3


@dataclass(frozen=True)
class Rewards:
    """Reward values (see the README of hrc_planner for how they were chosen)."""
    goal: float = 100.0      # R_goal: the robot takes a can
    obstacle: float = -100.0  # R_obs: the arm within D_obs of the table or a can
    human: float = -500.0    # R_hum: the arm moving within D_hum of a hand
    brake: float = -2.0      # R_SB: the sudden brake
    time: float = -1.0       # R_t: every step


@dataclass(frozen=True)
class HumanMotion:
    """The planner's model of a hand: hrc_sim's human model (straight line, Gaussian noise)."""
    speed: float = 0.5        # m/s
    noise: float = 0.01       # m / sqrt(s), per axis
    linger: float = 0.4       # s at the can
    drop_pause: float = 0.2   # s at the drop-off


@dataclass(frozen=True)
class ModelParams:
    dt: float = 0.1               # s, control step
    discount: float = 0.98
    d_g: float = 0.05             # m
    d_obs: float = 0.02           # m
    d_hum: float = 0.2            # m
    d_far: float = 0.35           # m
    hand_radius: float = 0.05     # m
    obs_grid: float = 0.05        # m, observation cell size
    rewards: Rewards = field(default_factory=Rewards)
    human: HumanMotion = field(default_factory=HumanMotion)


class StateLayout:
    """Column indices of the state rows."""
    U, V, S = 0, 1, 2
    HUMAN0 = 3
    PER_HUMAN = 6  # x, y, z, goal, phase, timer

    def __init__(self, n_humans: int, n_cans: int):
        self.n_humans = n_humans
        self.n_cans = n_cans
        self.cans0 = self.HUMAN0 + self.PER_HUMAN * n_humans
        self.step_col = self.cans0 + n_cans
        self.width = self.step_col + 1

    def hand(self, h: int) -> slice:
        base = self.HUMAN0 + self.PER_HUMAN * h
        return slice(base, base + 3)

    def goal(self, h: int) -> int:
        return self.HUMAN0 + self.PER_HUMAN * h + 3

    def phase(self, h: int) -> int:
        return self.HUMAN0 + self.PER_HUMAN * h + 4

    def timer(self, h: int) -> int:
        return self.HUMAN0 + self.PER_HUMAN * h + 5

    @property
    def cans(self) -> slice:
        return slice(self.cans0, self.cans0 + self.n_cans)


class RoadmapArrays:
    """What the model needs from an hrc_prm Roadmap, plus derived per-node and per-goal tables.

    Takes plain arrays so the model can be tested on small hand-made roadmaps.
    """

    def __init__(self, nodes, ee, dist, next_hop, goal_nodes, goal_points, velocity_limits,
                 capsule_a, capsule_b, capsule_r, clearance):
        self.nodes = np.asarray(nodes, dtype=np.float64)
        self.ee = np.asarray(ee, dtype=np.float64)
        self.dist = np.asarray(dist, dtype=np.float64)
        self.next_hop = np.asarray(next_hop, dtype=np.int64)
        self.goal_nodes = np.asarray(goal_nodes, dtype=np.int64)
        self.goal_points = np.asarray(goal_points, dtype=np.float64)
        self.vmax = np.asarray(velocity_limits, dtype=np.float64)
        self.cap_a = np.asarray(capsule_a, dtype=np.float64)   # (N, L, 3)
        self.cap_b = np.asarray(capsule_b, dtype=np.float64)
        self.cap_r = np.asarray(capsule_r, dtype=np.float64)   # (L,)
        self.clearance = np.asarray(clearance, dtype=np.float64)  # (N,)
        self.sphere_c, self.sphere_r = capsule_spheres(self.cap_a, self.cap_b, self.cap_r)
        n = len(self.nodes)
        self.node_goal = np.full(n, -1, dtype=np.int64)
        self.node_goal[self.goal_nodes] = np.arange(len(self.goal_nodes))
        self.time_to_goal = self._path_times()

    @classmethod
    def from_roadmap(cls, roadmap, robot, scenario):
        from hrc_prm.scenario import can_grasp_point  # planner-side only
        a, b, r = robot.link_capsules(roadmap.nodes)
        clearance = robot.distance_to_scene(roadmap.nodes, scenario)
        points = np.array([can_grasp_point(scenario.can(cid)) for cid in roadmap.goal_ids])
        return cls(roadmap.nodes, roadmap.ee, roadmap.dist, roadmap.next_hop, roadmap.goal_nodes,
                   points, robot.velocity_limits, a, b, r, clearance)

    def edge_time(self, u, v):
        """Seconds to traverse edge u -> v with every joint at most at its speed limit."""
        return np.max(np.abs(self.nodes[v] - self.nodes[u]) / self.vmax, axis=-1)

    def edge_length(self, u, v):
        return np.linalg.norm(self.nodes[v] - self.nodes[u], axis=-1)

    def _path_times(self) -> np.ndarray:
        """(G, N) seconds along the cached next-hop path to each goal (inf if unreachable)."""
        g_count, n = self.next_hop.shape
        t = np.full((g_count, n), np.inf)
        rows = np.arange(g_count)
        t[rows, self.goal_nodes] = 0.0
        nxt = self.next_hop
        has = nxt >= 0
        hop_time = np.where(has, self.edge_time(np.arange(n)[None, :], np.where(has, nxt, 0)), np.inf)
        for _ in range(n):
            cand = hop_time + t[rows[:, None], np.where(has, nxt, 0)]
            new = np.minimum(t, np.where(has, cand, np.inf))
            new[rows, self.goal_nodes] = 0.0
            if np.array_equal(new, t):
                break
            t = new
        return t


def capsule_spheres(a, b, r):
    """Spheres that cover each node's capsules: centres (N, P, 3) and radii (P,).

    Along a capsule of radius r, spheres of radius r * sqrt(2) spaced r apart cover it, so the
    clearance to a hand computed from them errs by at most (sqrt(2) - 1) r on the safe side.
    The planner needs this distance for every scenario at every step; spheres make it a
    single norm over (K, P) points instead of K x L segment projections.
    """
    a, b, r = np.asarray(a, float), np.asarray(b, float), np.asarray(r, float)
    length = np.linalg.norm(b - a, axis=2).max(axis=0)            # (L,)
    counts = np.maximum(1, np.ceil(length / np.maximum(r, 1e-6)).astype(int)) + 1
    centres, radii = [], []
    for link, n in enumerate(counts):
        t = np.linspace(0.0, 1.0, n)[None, :, None]
        centres.append(a[:, link:link + 1, :] + t * (b - a)[:, link:link + 1, :])
        radii.append(np.full(n, r[link] * np.sqrt(2.0)))
    return np.concatenate(centres, axis=1), np.concatenate(radii)


def _point_segment_distance(p, a, b):
    """Distance from points p (K, 1, 3) to segments a-b (K, L, 3) -> (K, L)."""
    ab = b - a
    denom = np.maximum(np.einsum("kli,kli->kl", ab, ab), 1e-12)
    t = np.clip(np.einsum("kli,kli->kl", p - a, ab) / denom, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


class HrcModel:
    """The HRC POMDP on DESPOT's batched model interface (see hrc_planner.despot.model)."""

    batched_actions = True
    obs_probability = None

    def __init__(self, roadmap: RoadmapArrays, human_starts, human_dropoffs,
                 params: ModelParams | None = None, max_hops: int = 8,
                 leaf_value: str = "race"):
        self.rm = roadmap
        self.p = params or ModelParams()
        self.discount = self.p.discount
        self.n_cans = len(roadmap.goal_nodes)
        self.brake_action = self.n_cans
        self.num_actions = self.n_cans + 1
        self.dropoffs = np.asarray(human_dropoffs, dtype=np.float64).reshape(-1, 3)
        self.starts = np.asarray(human_starts, dtype=np.float64).reshape(-1, 3)
        self.n_humans = len(self.dropoffs)
        self.layout = StateLayout(self.n_humans, self.n_cans)
        self.max_hops = max_hops
        # Fewest steps between two different goals (for the upper bound's later cans).
        gt = roadmap.time_to_goal[:, roadmap.goal_nodes]
        off = gt[~np.eye(self.n_cans, dtype=bool)] if self.n_cans > 1 else np.array([np.inf])
        finite = off[np.isfinite(off)]
        self.min_goal_gap_steps = max(1, int(np.floor(finite.min() / self.p.dt))) if finite.size else 1
        self._belief_source = None
        # Leaf values: "race" evaluates the rollout policy analytically (see race_value);
        # "rollout" leaves the solver to simulate default_action step by step.
        if leaf_value not in ("race", "rollout"):
            raise ValueError(f"leaf_value must be 'race' or 'rollout', got {leaf_value!r}")
        self.lower_bound = self.race_value if leaf_value == "race" else None
        # Steps from each can's grasp node to every other can along the cached paths.
        self.goal_to_goal_steps = np.ceil(gt.T / self.p.dt - 1e-9)  # [from, to]
        width = 3 * (1 + self.n_humans) + self.n_cans
        self._obs_mult = np.random.default_rng(0x0B5).integers(1, 2**62, size=width, dtype=np.int64) | 1

    # -- state helpers ---------------------------------------------------------------------
    def arm_position(self, states):
        """(u, v, s) of each scenario."""
        L = self.layout
        return (states[:, L.U].astype(np.int64), states[:, L.V].astype(np.int64), states[:, L.S])

    def arm_config(self, states):
        u, v, s = self.arm_position(states)
        return self.rm.nodes[u] + s[:, None] * (self.rm.nodes[v] - self.rm.nodes[u])

    def ee_position(self, states):
        u, v, s = self.arm_position(states)
        return self.rm.ee[u] + s[:, None] * (self.rm.ee[v] - self.rm.ee[u])

    def arm_hand_distance(self, states, h: int):
        """Clearance (m) between the arm's capsules and hand h's sphere, (K,)."""
        u, v, s = self.arm_position(states)
        c_u = self.rm.sphere_c[u]
        c = c_u + s[:, None, None] * (self.rm.sphere_c[v] - c_u)
        diff = c - states[:, self.layout.hand(h)][:, None, :]
        d = np.sqrt(np.einsum("kpi,kpi->kp", diff, diff)) - self.rm.sphere_r[None, :]
        return d.min(axis=1) - self.p.hand_radius

    def min_hand_distance(self, states):
        if self.n_humans == 0:
            return np.full(len(states), np.inf)
        return np.min([self.arm_hand_distance(states, h) for h in range(self.n_humans)], axis=0)

    def remaining(self, states):
        return states[:, self.layout.cans] > 0.5

    # -- the generative model --------------------------------------------------------------
    def step(self, states, action, randoms):
        p, L, rm = self.p, self.layout, self.rm
        k = len(states)
        s2 = states.copy()
        act = np.broadcast_to(np.asarray(action, dtype=np.int64), (k,))
        rewards = np.full(k, p.rewards.time)
        remaining = self.remaining(s2)
        goal = np.minimum(act, self.n_cans - 1)
        wants_move = act < self.n_cans
        valid_goal = wants_move & remaining[np.arange(k), goal]
        brake = ~valid_goal
        rewards[brake] += p.rewards.brake
        u, v, s = self.arm_position(s2)
        moved = np.zeros(k, dtype=bool)

        idx = np.nonzero(valid_goal)[0]
        if idx.size:
            u_i, v_i, s_i, g_i = u[idx], v[idx], s[idx].copy(), goal[idx]
            # Mid-edge: go on to v or turn back to u, whichever is shorter toward the goal.
            mid = v_i != u_i
            w = rm.edge_length(u_i, v_i)
            fwd = (1.0 - s_i) * w + rm.dist[g_i, v_i]
            back = s_i * w + rm.dist[g_i, u_i]
            turn = mid & (back < fwd)
            u_i, v_i = np.where(turn, v_i, u_i), np.where(turn, u_i, v_i)
            s_i = np.where(turn, 1.0 - s_i, s_i)
            budget = np.full(idx.size, p.dt)
            active = np.ones(idx.size, dtype=bool)
            start_cfg = rm.nodes[u_i] + s_i[:, None] * (rm.nodes[v_i] - rm.nodes[u_i])
            for _ in range(self.max_hops):
                at_node = active & (u_i == v_i)
                arrived = at_node & (u_i == rm.goal_nodes[g_i])
                active &= ~arrived
                need_hop = at_node & active
                nh = rm.next_hop[g_i, u_i]
                stuck = need_hop & (nh < 0)
                active &= ~stuck
                need_hop &= ~stuck
                v_i = np.where(need_hop, nh, v_i)
                s_i = np.where(need_hop, 0.0, s_i)
                if not active.any():
                    break
                t_edge = np.maximum(rm.edge_time(u_i, v_i), 1e-9)
                left = (1.0 - s_i) * t_edge
                finish = active & (budget >= left)
                partial = active & ~finish
                s_i = np.where(partial, s_i + budget / t_edge, s_i)
                budget = np.where(finish, budget - left, np.where(partial, 0.0, budget))
                # Nodes reached this hop: the arm now sits at v.
                u_i = np.where(finish, v_i, u_i)
                s_i = np.where(finish, 0.0, s_i)
                # Passing a goal node of a remaining can takes that can.
                ng = np.where(finish, rm.node_goal[u_i], -1)
                take = ng >= 0
                if take.any():
                    rows = idx[take]
                    still = s2[rows, L.cans0 + ng[take]] > 0.5
                    s2[rows[still], L.cans0 + ng[take][still]] = 0.0
                    rewards[rows[still]] += p.rewards.goal
                active &= budget > 1e-12
            end_cfg = rm.nodes[u_i] + s_i[:, None] * (rm.nodes[v_i] - rm.nodes[u_i])
            moved[idx] = np.any(np.abs(end_cfg - start_cfg) > 1e-9, axis=1)
            s2[idx, L.U], s2[idx, L.V], s2[idx, L.S] = u_i, v_i, s_i

        # Humans, after the arm: the robot wins a can both reach in the same step.
        if self.n_humans:
            draws = prng.uniforms(randoms, 8 * self.n_humans)
            for h in range(self.n_humans):
                self._step_human(s2, h, draws[:, 8 * h:8 * h + 8])

        # Penalties at the new position.
        if self.n_humans:
            near = self.min_hand_distance(s2) < p.d_hum
            rewards[moved & near] += p.rewards.human
        un, vn, sn = self.arm_position(s2)
        clear = np.minimum(rm.clearance[un], np.where(sn > 0, rm.clearance[vn], np.inf))
        rewards[clear < p.d_obs] += p.rewards.obstacle
        s2[:, L.step_col] += 1
        terminal = ~self.remaining(s2).any(axis=1)
        return s2, rewards, self.observe(s2), terminal

    def _step_human(self, s2, h, u):
        p, L = self.p, self.layout
        hm = p.human
        k = len(s2)
        pos = s2[:, L.hand(h)]
        goal = s2[:, L.goal(h)].astype(np.int64)
        phase = s2[:, L.phase(h)].astype(np.int64)
        timer = s2[:, L.timer(h)] - p.dt
        remaining = self.remaining(s2)
        noise = prng.normals(u[:, :6]) * (hm.noise * np.sqrt(p.dt))
        pick = u[:, 6]

        # Reaching for a can that is gone: pick another remaining can.
        gone = (phase == REACH) & ~remaining[np.arange(k), np.clip(goal, 0, self.n_cans - 1)]
        # Idle after a drop-off: start the next reach once the pause is over.
        restart = (phase == IDLE) & (timer <= 0)
        if gone.any() or restart.any():
            goal = np.where(gone | restart, _choose_remaining(remaining, pick), goal)
        phase = np.where(restart, REACH, phase)
        no_goal = goal < 0
        phase = np.where((phase == REACH) & no_goal, IDLE, phase)

        target = np.where((phase == CARRY)[:, None], self.dropoffs[h][None, :],
                          self.rm.goal_points[np.clip(goal, 0, self.n_cans - 1)])
        moving = (phase == REACH) | (phase == CARRY)
        delta = target - pos
        dist = np.linalg.norm(delta, axis=1)
        stride = np.minimum(hm.speed * p.dt, dist)
        unit = delta / np.maximum(dist, 1e-12)[:, None]
        new_pos = np.where(moving[:, None], pos + unit * stride[:, None] + noise, pos)
        left = np.linalg.norm(target - new_pos, axis=1)

        grasp = (phase == REACH) & (left <= p.d_g) & ~no_goal
        rows = np.nonzero(grasp)[0]
        s2[rows, L.cans0 + goal[rows]] = 0.0
        phase = np.where(grasp, GRASP, phase)
        timer = np.where(grasp, hm.linger, timer)
        carry = (phase == GRASP) & (timer <= 0) & ~grasp
        phase = np.where(carry, CARRY, phase)
        dropped = (phase == CARRY) & (left <= 0.02) & ~carry
        phase = np.where(dropped, IDLE, phase)
        timer = np.where(dropped, hm.drop_pause, timer)
        s2[:, L.hand(h)] = new_pos
        s2[:, L.goal(h)] = goal
        s2[:, L.phase(h)] = phase
        s2[:, L.timer(h)] = timer

    def observe(self, states):
        """Grid cells of the end effector and every hand, and the remaining cans, as one code."""
        L = self.layout
        cols = [self.ee_position(states)] + [states[:, L.hand(h)] for h in range(self.n_humans)]
        cells = np.floor(np.concatenate(cols, axis=1) / self.p.obs_grid).astype(np.int64)
        feats = np.concatenate([cells, (states[:, L.cans] > 0.5).astype(np.int64)], axis=1)
        with np.errstate(over="ignore"):
            return feats @ self._obs_mult   # int64 matmul wraps: a multiplicative hash

    # -- bounds and default policy ---------------------------------------------------------
    def steps_to_goals(self, states):
        """(K, G) control steps to reach each can along its roadmap path from where the arm is."""
        u, v, s = self.arm_position(states)
        rm = self.rm
        t_u = rm.time_to_goal[:, u].T + (s * rm.edge_time(u, v))[:, None]
        t_v = rm.time_to_goal[:, v].T + ((1.0 - s) * rm.edge_time(u, v))[:, None]
        return np.ceil(np.minimum(t_u, t_v) / self.p.dt - 1e-9)

    def default_action(self, states, depth=0, groups=None):
        """The paper's rollout policy: follow the roadmap to a can, stop while a hand is near.

        The can is the one the arm reaches soonest, skipping the can nearest each hand when
        another is left; the arm brakes while any hand is within D_far. Uses only observed
        quantities (arm, hands, remaining cans), never a hidden goal.
        """
        remaining = self.remaining(states)
        steps = np.where(remaining, self.steps_to_goals(states), np.inf)
        for h in range(self.n_humans):
            hand = states[:, self.layout.hand(h)]
            d = np.linalg.norm(self.rm.goal_points[None, :, :] - hand[:, None, :], axis=2)
            d = np.where(remaining, d, np.inf)
            nearest = np.argmin(d, axis=1)
            several = remaining.sum(axis=1) > 1
            rows = np.nonzero(several)[0]
            steps[rows, nearest[rows]] = np.inf
        choice = np.argmin(steps, axis=1)
        ok = np.isfinite(steps[np.arange(len(states)), choice])
        action = np.where(ok, choice, self.brake_action)
        if self.n_humans:
            action = np.where(self.min_hand_distance(states) < self.p.d_far, self.brake_action, action)
        return action.astype(np.int64)

    def upper_bound(self, states):
        """R_goal for every remaining can at the earliest times the arm could reach them.

        The arm reaches its first can after t0 steps (the unobstructed roadmap time) and each
        further can at least min_goal_gap steps later; time and brake penalties are dropped.
        Valid as an upper bound, unlike the paper's single-can gamma^t R_goal, because it
        counts every can the robot could still take.
        """
        remaining = self.remaining(states)
        n_rem = remaining.sum(axis=1)
        steps = np.where(remaining, self.steps_to_goals(states), np.inf).min(axis=1)
        steps = np.where(np.isfinite(steps), np.maximum(steps, 1), 0)
        g = self.discount
        gap = self.min_goal_gap_steps
        i = np.arange(self.n_cans)[None, :]
        terms = np.where(i < n_rem[:, None], g ** (steps[:, None] - 1 + i * gap), 0.0)
        return self.p.rewards.goal * terms.sum(axis=1)

    def race_value(self, states, cans_ahead: int = 4):
        """Value of the rollout policy's plan, computed instead of simulated.

        The arm visits the remaining cans nearest-first along the roadmap (a plan that uses
        only observed quantities). Each human races for its current goal in a straight line at
        its model speed; a can the human reaches first is lost to the arm, which then goes on
        from that can's grasp node. The first `cans_ahead` cans of the plan are counted, with
        R_t for every step until the last of them. Interactions near the hand are left to the
        tree, which simulates them step by step, so this is an estimate of the rollout value,
        not a strict bound; it costs a few vectorized operations instead of a rollout.
        """
        k = len(states)
        rows = np.arange(k)
        g = self.discount
        remaining = self.remaining(states).copy()
        steps = np.where(remaining, self.steps_to_goals(states), np.inf)
        human_eta = np.full((k, self.n_cans), np.inf)
        speed_steps = self.p.human.speed * self.p.dt
        for h in range(self.n_humans):
            L = self.layout
            goal = states[:, L.goal(h)].astype(np.int64)
            reaching = (states[:, L.phase(h)] == REACH) & (goal >= 0)
            gi = np.clip(goal, 0, self.n_cans - 1)
            d = np.linalg.norm(self.rm.goal_points[gi] - states[:, L.hand(h)], axis=1)
            eta = np.where(reaching, np.ceil(np.maximum(d - self.p.d_g, 0.0) / speed_steps), np.inf)
            human_eta[rows, gi] = np.minimum(human_eta[rows, gi], eta)
        value = np.zeros(k)
        clock = np.zeros(k)
        for _ in range(min(cans_ahead, self.n_cans)):
            nxt = np.argmin(steps, axis=1)
            t = steps[rows, nxt]
            ok = np.isfinite(t)
            if not ok.any():
                break
            gets = ok & (t < human_eta[rows, nxt])
            value += np.where(gets, self.p.rewards.goal * g ** np.maximum(t - 1, 0), 0.0)
            clock = np.where(ok, t, clock)
            remaining[rows[ok], nxt[ok]] = False
            steps = np.where(remaining & ok[:, None],
                             t[:, None] + self.goal_to_goal_steps[nxt], np.where(ok[:, None], steps, np.inf))
            steps = np.where(remaining, steps, np.inf)
        value += self.p.rewards.time * (1.0 - g ** clock) / (1.0 - g)
        return value

    # -- belief ----------------------------------------------------------------------------
    def set_belief_source(self, source):
        """`source(rng, n) -> (n, D)` particles; the planner sets it every control step."""
        self._belief_source = source

    def initial_belief(self, rng, n):
        if self._belief_source is None:
            raise RuntimeError("HrcModel.initial_belief: no belief source set (call make_particles)")
        return self._belief_source(rng, n)

    def legal_actions(self, state=None):
        return range(self.num_actions)

    def recover_belief(self, rng, n, action, obs):
        return None

    def make_particles(self, rng, n, arm_uvs, hands, remaining, goal_probs, phases=None):
        """n particles: the observed arm, hands and cans; each hand's hidden goal drawn from
        its goal belief (probabilities over can indices, zero for cans that are gone)."""
        L = self.layout
        x = np.zeros((n, L.width))
        x[:, L.U], x[:, L.V], x[:, L.S] = arm_uvs
        rem = np.asarray(remaining, dtype=bool)
        x[:, L.cans] = rem
        for h in range(self.n_humans):
            x[:, L.hand(h)] = hands[h]
            probs = np.where(rem, np.asarray(goal_probs[h], dtype=np.float64), 0.0)
            if probs.sum() <= 0:
                probs = rem.astype(np.float64)
            if probs.sum() <= 0:
                x[:, L.goal(h)] = -1
                x[:, L.phase(h)] = IDLE
                continue
            x[:, L.goal(h)] = rng.choice(self.n_cans, size=n, p=probs / probs.sum())
            x[:, L.phase(h)] = REACH if phases is None else phases[h]
        return x


def _choose_remaining(remaining, u):
    """Index of a uniformly chosen remaining can per row (-1 when none remain)."""
    n_rem = remaining.sum(axis=1)
    rank = np.minimum(np.floor(u * n_rem), np.maximum(n_rem - 1, 0)).astype(np.int64)
    csum = np.cumsum(remaining, axis=1)
    choice = np.argmax(csum > rank[:, None], axis=1)
    return np.where(n_rem > 0, choice, -1)
