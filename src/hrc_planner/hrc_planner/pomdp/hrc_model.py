"""The table-clearing POMDP of the paper (section III-B/C) as a batched DESPOT model.

Everything is batched over the K scenarios of a belief node: one `step` call advances the
arm, every human and the set of remaining cans for all scenarios, in one compiled loop
(kernels.step); this class owns the state layout, the parameters and the bounds.

State (one float64 row per scenario, see `StateLayout`): the arm's place on the roadmap
(it last left node u for node v and has covered the fraction s of that edge; u == v, s == 0
at a node), per human the hand position, the hidden goal (a can index), a `Phase` and a
phase timer, then one 0/1 flag per can still on the table, and the step count.

Actions: 0 .. G-1 "move one control step toward can g along the cached roadmap path" (the
paper's "choose a goal and move toward it"), G is SB, the sudden brake that keeps the arm
still. Moving toward a can that is gone brakes (and pays R_SB), so the search learns to avoid
it. Observations (noise-free, as in the paper): the end-effector position and every hand
position on a grid, plus which cans remain, hashed to one int64 code.

The model's behaviour is its parameters (`ModelParams`) and its decision rules
(`DecisionRules`), fixed at construction. The rules default to the shipped ones, and the
parameters to the shipped values but for the scenario's distances and hand radius (which
hrc_planner.config.model_params takes from the scenario): `HrcModel(arrays, starts,
dropoffs, model_params(cfg, scenario))` is the model the planner node and the runner use.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hrc_planner.pomdp import kernels
from hrc_planner.pomdp import rng as prng
from hrc_planner.pomdp.decision_rules import DecisionRules
from hrc_planner.pomdp.kernels import Phase

# Roadmap hops the arm may take in one control step: a full-speed step crosses a few short
# edges at most, and the bound keeps a step's cost fixed.
MAX_HOPS = 8
# Uniforms per hand and step drawn from a scenario's random number: 6 for the hand's noise
# (3 Box-Muller pairs), 1 for a new goal, 1 unused.
DRAWS_PER_HAND = 8
# Takes the team value follows one by one before it counts the rest at the team's mean rate:
# more than the default table's cans, and a cost per leaf that does not grow with the table.
TEAM_EVENTS = 8
# Seed of the observation hash's multipliers: fixed, so a state's code is the same in every run.
OBS_HASH_SEED = 0x0B5


@dataclass(frozen=True)
class Rewards:
    """Reward values (see the README of hrc_planner for how they were chosen)."""
    goal: float = 100.0      # R_goal: the robot takes a can
    # a person takes a can: the table is cleared by both, so its progress is the robot's
    # too (0: only the robot's cans count, the paper's reward)
    person_goal: float = 100.0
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
    dropoff_tolerance: float = 0.02  # m: a hand this near its drop-off is there (as hrc_sim's)
    # The person's reaction to the arm's tool point (kernels._reaction_factor), off (as the
    # default, oblivious person) or with hrc_sim's `typical` preset: slow within 0.45 m of a
    # moving tool, to 0.4 of the speed at 0.2 m, stopped inside; wait near the can while the
    # tool is within 0.25 m of it.
    reaction: bool = False
    slow_distance: float = 0.45
    stop_distance: float = 0.20
    min_speed_factor: float = 0.4
    target_clear: float = 0.25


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
    contact_margin: float = 0.02  # m: clearance below this counts as touching the hand
    # The shield (kernels.step): no move within D_hum + shield_band of a hand, a margin so
    # that the arm stands before the hand is within D_hum, not at it ...
    shield_band: float = 0.03     # m
    # ... unless braking would leave the hand within contact_margin + touch_margin of the
    # standing arm: the hand is about to touch it, and moving may avoid the contact.
    touch_margin: float = 0.03    # m
    # Metres of arm motion per radian of the fastest joint, a bound above the UR5e's reach:
    # the stopping rule's cheap pre-test, which picks the rows whose brake path is simulated.
    reach_per_radian: float = 1.2  # m / rad
    # The world's speed and separation monitor (hrc_sim.safety) in the model (kernels._ssm_cap):
    # off, or its K (m/s), T_r (s), C + Z_d + Z_r (m) and jerk-ramp delay T_j (s)
    ssm: bool = False
    # The leaf value's arm legs under the monitor (team_value): scale = (d - offset) / slope
    # for a tool point d from a hand's centre, at least floor. The world's median scale
    # against that distance while the arm moves (scripts/fit_monitor_leaf.py, greedy on
    # development seeds) is near offset 0.2 m, slope 0.8 m; the monitor's own terms at full
    # path speed (K T_s1 = 1.0 m) are twice as steep: the arm seldom moves at full speed.
    ssm_leaf: bool = False
    ssm_leaf_offset: float = 0.2
    ssm_leaf_slope: float = 0.8
    ssm_floor: float = 0.1
    ssm_human_speed: float = 2.0
    ssm_reaction_time: float = 0.1
    ssm_margin: float = 0.03
    ssm_ramp_s: float = 0.01
    rewards: Rewards = field(default_factory=Rewards)
    human: HumanMotion = field(default_factory=HumanMotion)


class StateLayout:
    """Column indices of the state rows."""
    U, V, S, SPEED, HEADING = 0, 1, 2, 3, 4
    HUMAN0 = 5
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

    def hands0(self) -> np.ndarray:
        """(H,) int64: each human's first column (its hand's x)."""
        return np.array([self.HUMAN0 + self.PER_HUMAN * h for h in range(self.n_humans)],
                        dtype=np.int64)

    def kernel_cols(self) -> np.ndarray:
        """The columns as the compiled kernels take them (a kernels.STATE_COLS record)."""
        return kernels.record(kernels.STATE_COLS, u=self.U, v=self.V, s=self.S,
                              speed=self.SPEED, heading=self.HEADING, cans0=self.cans0,
                              n_cans=self.n_cans, step=self.step_col)


class RoadmapArrays:
    """What the model needs from an hrc_prm Roadmap, plus derived per-node and per-goal tables.

    Takes plain arrays so the model can be tested on small hand-made roadmaps.
    """

    def __init__(self, nodes, ee, dist, next_hop, goal_nodes, goal_points, velocity_limits,
                 capsule_a, capsule_b, capsule_r, clearance, acceleration_limits=None,
                 home=None, jerk_limits=None):
        """dist, next_hop, goal_nodes: one row per can (G rows). home, optional, is
        (dist_row (N,), next_hop_row (N,), node): the retreat target, appended as row G, so
        the arrays hold G + 1 "targets" while goal_points and node_goal stay per can."""
        if home is not None:
            dist = np.vstack([dist, np.asarray(home[0], float)[None, :]])
            next_hop = np.vstack([next_hop, np.asarray(home[1], np.int64)[None, :]])
            goal_nodes = np.append(np.asarray(goal_nodes, np.int64), int(home[2]))
        self.nodes = np.asarray(nodes, dtype=np.float64)
        self.ee = np.asarray(ee, dtype=np.float64)
        self.dist = np.asarray(dist, dtype=np.float64)
        self.next_hop = np.asarray(next_hop, dtype=np.int64)
        self.goal_nodes = np.asarray(goal_nodes, dtype=np.int64)
        self.goal_points = np.asarray(goal_points, dtype=np.float64)
        self.vmax = np.asarray(velocity_limits, dtype=np.float64)
        self.amax = (np.full_like(self.vmax, np.inf) if acceleration_limits is None
                     else np.asarray(acceleration_limits, dtype=np.float64))
        self.jmax = (np.full_like(self.vmax, np.inf) if jerk_limits is None
                     else np.asarray(jerk_limits, dtype=np.float64))
        # Path acceleration (fraction of the speed limit per second) of the motion law: the
        # tightest joint's a / v, lowered so that a rest-to-rest edge takes what the world's
        # jerk-limited tracker takes: a trapezoid plus a / j (a / (2 j) at its start and at
        # its stop), 1 / alpha = v / a + a / j.
        ratio = float(np.min(self.amax / self.vmax))
        delay = float(np.max(self.amax / self.jmax)) if np.all(np.isfinite(self.amax)) else 0.0
        self.path_accel = 1.0 / (1.0 / ratio + delay) if np.isfinite(ratio) else np.inf
        self.cap_a = np.asarray(capsule_a, dtype=np.float64)   # (N, L, 3)
        self.cap_b = np.asarray(capsule_b, dtype=np.float64)
        self.cap_r = np.asarray(capsule_r, dtype=np.float64)   # (L,)
        self.clearance = np.asarray(clearance, dtype=np.float64)  # (N,)
        self.sphere_c, self.sphere_r = capsule_spheres(self.cap_a, self.cap_b, self.cap_r)
        n = len(self.nodes)
        self.node_goal = np.full(n, -1, dtype=np.int64)
        self.n_cans = len(self.goal_points)
        self.node_goal[self.goal_nodes[:self.n_cans]] = np.arange(self.n_cans)
        self.time_to_goal = self._path_times()

    @classmethod
    def from_roadmap(cls, roadmap, robot, scenario):
        from hrc_prm.scenario import can_grasp_point  # planner-side only
        a, b, r = robot.link_capsules(roadmap.nodes)
        clearance = robot.distance_to_scene(roadmap.nodes, scenario)
        points = np.array([can_grasp_point(scenario.can(cid)) for cid in roadmap.goal_ids])
        return cls(roadmap.nodes, roadmap.ee, roadmap.dist, roadmap.next_hop, roadmap.goal_nodes,
                   points, robot.velocity_limits, a, b, r, clearance, robot.acceleration_limits,
                   home=home_row(roadmap.indptr, roadmap.indices, roadmap.weights, roadmap.start_node),
                   jerk_limits=robot.jerk_limits)

    def capsule_clearance(self, points, hand_radius):
        """(N,) clearance (m) of the arm at every roadmap node to the nearest of `points`
        (M, 3), hands of radius hand_radius: the exact capsule distance.

        The model's step measures the same clearance on the covering spheres instead
        (capsule_spheres), which is cheaper per scenario and errs on the safe side by at most
        (sqrt(2) - 1) r; this is the reference, and what a whole-roadmap query
        (predict_then_act's blocked nodes) needs.
        """
        d = np.full(len(self.nodes), np.inf)
        for pnt in np.asarray(points, dtype=np.float64).reshape(-1, 3):
            p = np.broadcast_to(pnt, (len(self.nodes), 1, 3))
            d = np.minimum(d, (_point_segment_distance(p, self.cap_a, self.cap_b)
                               - self.cap_r[None, :]).min(axis=1))
        return d - hand_radius

    def edge_time(self, u, v):
        """Seconds to traverse edge u -> v at full speed, every joint at most at its limit."""
        return np.max(np.abs(self.nodes[v] - self.nodes[u]) / self.vmax, axis=-1)

    def move_time(self, u, v):
        """Seconds from rest at u to rest at v along the edge (kernels.rest_to_rest)."""
        t = np.asarray(self.edge_time(u, v), dtype=float)
        a = self.path_accel
        if not np.isfinite(a):
            return t
        return np.where(t >= 1.0 / a, t + 1.0 / a, 2.0 * np.sqrt(np.maximum(t, 0.0) / a))

    def edge_length(self, u, v):
        return np.linalg.norm(self.nodes[v] - self.nodes[u], axis=-1)

    def _path_times(self) -> np.ndarray:
        """(G, N) seconds along the cached next-hop path to each goal from rest at each node,
        at rest at every node on the way (inf if unreachable)."""
        g_count, n = self.next_hop.shape
        t = np.full((g_count, n), np.inf)
        rows = np.arange(g_count)
        t[rows, self.goal_nodes] = 0.0
        nxt = self.next_hop
        has = nxt >= 0
        hop_time = np.where(has, self.move_time(np.arange(n)[None, :], np.where(has, nxt, 0)), np.inf)
        for _ in range(n):
            cand = hop_time + t[rows[:, None], np.where(has, nxt, 0)]
            new = np.minimum(t, np.where(has, cand, np.inf))
            new[rows, self.goal_nodes] = 0.0
            if np.array_equal(new, t):
                break
            t = new
        return t


def home_row(indptr, indices, weights, node):
    """Distance to `node` and next hop toward it from every node (undirected roadmap)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra
    n = len(indptr) - 1
    graph = csr_matrix((np.asarray(weights, float), np.asarray(indices), np.asarray(indptr)), shape=(n, n))
    dist, pred = dijkstra(graph, directed=False, indices=int(node), return_predecessors=True)
    nxt = np.where(pred < 0, -1, pred).astype(np.int64)
    nxt[int(node)] = -1
    return dist, nxt, int(node)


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
    """The HRC POMDP on DESPOT's batched model interface (see hrc_planner.despot.model).

    `rules` are DESPOT's decision rules (DecisionRules; the model uses all but the solver's
    default_fallback): the model's arm obeys the planner's reactive shield with them, so the
    search plans with the dynamics that are executed instead of races the shield would stop,
    and the leaf value follows them. Everything the compiled kernels need is built here once;
    the model holds no state between calls.
    """

    batched_actions = True
    obs_probability = None

    def __init__(self, roadmap: RoadmapArrays, human_starts, human_dropoffs,
                 params: ModelParams | None = None, rules: DecisionRules = DecisionRules()):
        self.rm = roadmap
        self.rules = rules
        self.p = params or ModelParams()
        self.discount = self.p.discount
        self.n_cans = roadmap.n_cans
        self.n_targets = len(roadmap.goal_nodes)           # cans, plus home if the roadmap has it
        self.home_action = self.n_cans if self.n_targets > self.n_cans else None
        self.brake_action = self.n_targets
        self.num_actions = self.n_targets + 1
        self.dropoffs = np.asarray(human_dropoffs, dtype=np.float64).reshape(-1, 3)
        self.starts = np.asarray(human_starts, dtype=np.float64).reshape(-1, 3)
        self.n_humans = len(self.dropoffs)
        self.layout = StateLayout(self.n_humans, self.n_cans)
        L = self.layout
        self._hand_cols = np.array([c for h in range(self.n_humans)
                                    for c in range(L.hand(h).start, L.hand(h).stop)], dtype=np.int64)
        self._human_cols = L.hands0()
        self._goal_cols = np.array([L.goal(h) for h in range(self.n_humans)], dtype=np.int64)
        self._phase_cols = np.array([L.phase(h) for h in range(self.n_humans)], dtype=np.int64)
        # Path speed change per step, as a fraction of the speed limit: the motion law's path
        # acceleration (RoadmapArrays.path_accel) times dt.
        self.accel_per_step = float(roadmap.path_accel * self.p.dt)
        # Steps of a brake from full speed (the stopping test's horizon).
        self._stop_steps = int(np.ceil(1.0 / self.accel_per_step - 1e-9))
        # Fewest steps between two different goals (for the upper bound's later cans).
        gt = roadmap.time_to_goal[:self.n_cans][:, roadmap.goal_nodes[:self.n_cans]]
        off = gt[~np.eye(self.n_cans, dtype=bool)] if self.n_cans > 1 else np.array([np.inf])
        finite = off[np.isfinite(off)]
        self.min_goal_gap_steps = max(1, int(np.floor(finite.min() / self.p.dt))) if finite.size else 1
        # Fewest steps between two takes of one person: the linger at the can, the way to the
        # drop-off and the pause there, and back to the nearest can, at the model's hand speed
        # less 0.05 m for the hand's noise (for the upper bound).
        hm = self.p.human
        # (H, G) m from each person's drop-off to each can
        to_cans = (np.linalg.norm(roadmap.goal_points[None, :, :] - self.dropoffs[:, None, :], axis=2)
                   if self.n_cans else np.zeros((len(self.dropoffs), 1)))
        near, far = to_cans.min(axis=1), to_cans.mean(axis=1)
        walk = np.maximum(2.0 * near - self.p.d_g - hm.dropoff_tolerance - 0.05, 0.0)
        self.person_gap_steps = np.maximum(1, np.floor(
            (hm.linger + hm.drop_pause) / self.p.dt + walk / (hm.speed * self.p.dt))).astype(np.int64)
        # The team value's tail: the arm's median steps between two cans and each person's
        # cycle (linger, pause, to the drop-off and back), taking cans together.
        arm_gap = float(np.median(finite)) / self.p.dt if finite.size else 1.0
        cycle = (hm.linger + hm.drop_pause) / self.p.dt + 2.0 * far / (hm.speed * self.p.dt)
        rate = 1.0 / max(arm_gap, 1.0) + float(np.sum(1.0 / np.maximum(cycle, 1.0)))
        self._tail_gap = 1.0 / rate
        # Mean steps from a drop-off to a can (the team value's people).
        self._reach_steps = np.maximum(far - self.p.d_g, 0.0) / (hm.speed * self.p.dt)
        # Steps from each can's grasp node to every other can along the cached paths.
        self.goal_to_goal_steps = np.ascontiguousarray(np.ceil(gt.T / self.p.dt - 1e-9))  # [from, to]
        self._time_to_cans = np.ascontiguousarray(roadmap.time_to_goal[:self.n_cans])
        width = 3 * (1 + self.n_humans) + self.n_cans
        self._obs_mult = (np.random.default_rng(OBS_HASH_SEED).integers(1, 2**62, size=width,
                                                                         dtype=np.int64) | 1)
        # What the compiled kernels take, built once (kernels' module docstring).
        self._cols = L.kernel_cols()
        rm = roadmap
        self._tables = kernels.StepTables(
            nodes=rm.nodes, vmax=rm.vmax, dist=rm.dist, next_hop=rm.next_hop,
            goal_nodes=rm.goal_nodes, node_goal=rm.node_goal, ee=rm.ee, sphere_c=rm.sphere_c,
            sphere_r=rm.sphere_r, clearance=rm.clearance, goal_points=rm.goal_points,
            dropoffs=self.dropoffs, obs_mult=self._obs_mult,
            replay=np.zeros((self.n_humans, 0, 7)))
        self.set_replay(None)
        self._step_params = self._kernel_step_params()
        self._race_params = self._kernel_race_params()

    def _kernel_step_params(self) -> np.ndarray:
        p, r, hm, rules = self.p, self.p.rewards, self.p.human, self.rules
        return kernels.record(
            kernels.STEP_PARAMS, dt=p.dt, dv=self.accel_per_step, stop_steps=self._stop_steps,
            max_hops=MAX_HOPS, home_action=-1 if self.home_action is None else self.home_action,
            r_goal=r.goal, r_person=r.person_goal, r_obs=r.obstacle, r_hum=r.human, r_sb=r.brake, r_t=r.time,
            d_g=p.d_g, d_obs=p.d_obs, d_hum=p.d_hum, d_far=p.d_far, hand_radius=p.hand_radius,
            contact_margin=p.contact_margin, shield_band=p.shield_band,
            touch_margin=p.touch_margin, reach_per_radian=p.reach_per_radian,
            stop_d_hum=p.d_hum + rules.stopping_margin, vmax_max=np.max(self.rm.vmax),
            stride=hm.speed * p.dt, linger=hm.linger, drop_pause=hm.drop_pause,
            dropoff_tolerance=hm.dropoff_tolerance, obs_grid=p.obs_grid,
            shield_relative=rules.shield_relative, shield_band_escape=rules.shield_band_escape,
            shield_stopping=rules.shield_stopping, ssm=p.ssm, ssm_k=p.ssm_human_speed,
            ssm_tr=p.ssm_reaction_time, ssm_z=p.ssm_margin, ssm_tj=p.ssm_ramp_s,
            ssm_ts1=1.0 / max(self.rm.path_accel, 1e-9), react=hm.reaction,
            react_slow=hm.slow_distance, react_stop=hm.stop_distance,
            react_min=hm.min_speed_factor, react_clear=hm.target_clear)

    def _kernel_race_params(self) -> np.ndarray:
        p, hm = self.p, self.p.human
        # A race the arm loses leaves it next to the hand, which the shield does not let it
        # move near: it goes on only when the hand has lingered and carried its can D_far away.
        hold_steps = np.ceil(hm.linger / p.dt) + np.ceil(p.d_far / (hm.speed * p.dt))
        return kernels.record(
            kernels.RACE_PARAMS, commit_heading=self.rules.commit_heading, d_g=p.d_g,
            stride=hm.speed * p.dt, hold_steps=hold_steps, discount=self.discount,
            r_goal=p.rewards.goal, r_person=p.rewards.person_goal, r_t=p.rewards.time, dt_s=p.dt,
            linger_steps=hm.linger / p.dt, pause_steps=hm.drop_pause / p.dt,
            max_events=TEAM_EVENTS, tail_gap=self._tail_gap, ssm=p.ssm_leaf,
            ssm_c0=p.ssm_leaf_offset, ssm_b=p.ssm_leaf_slope, ssm_floor=p.ssm_floor)

    def set_replay(self, replay) -> None:
        """The people's known future for the searches that follow, or None (the model's
        people). replay (H, R, 7): per control step from now (row 0: now) the hand point,
        goal, phase, timer and the can taken in the step that ended there (-1: none); the
        step then replays it (kernels._replay_hands) and the leaf value takes the cans at
        the recorded steps (kernels.team_value)."""
        h = self.n_humans
        replay = np.zeros((h, 0, 7)) if replay is None else np.ascontiguousarray(replay, dtype=np.float64)
        if replay.ndim != 3 or replay.shape[0] != h or replay.shape[2] != 7:
            raise ValueError(f"replay must be (humans={h}, steps, 7), got {replay.shape}")
        self._tables = self._tables._replace(replay=replay)
        takes = [np.flatnonzero(replay[i, :, 6] >= 0) for i in range(h)]
        m = max([len(t) for t in takes], default=0)
        self._sched_t = np.full((h, m), np.inf)
        self._sched_can = np.full((h, m), -1, dtype=np.int64)
        for i, t in enumerate(takes):
            self._sched_t[i, :len(t)] = t
            self._sched_can[i, :len(t)] = replay[i, t, 6].astype(np.int64)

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
        return self._clearance(states, self._human_cols[h:h + 1])

    def min_hand_distance(self, states):
        """Clearance (m) between the arm and the nearest hand, (K,) (inf with no hands)."""
        return self._clearance(states, self._human_cols)

    def _clearance(self, states, human_cols):
        """On the covering spheres (capsule_spheres; RoadmapArrays.capsule_clearance is exact)."""
        return kernels.hand_clearance(np.ascontiguousarray(states, dtype=np.float64),
                                      self._cols, human_cols, self.rm.sphere_c,
                                      self.rm.sphere_r, self.p.hand_radius)

    def remaining(self, states):
        return states[:, self.layout.cans] > 0.5

    # -- the generative model --------------------------------------------------------------
    def step(self, states, action, randoms):
        """One step of every scenario row: (next states, rewards, observations, terminal).

        The arm moves one control step toward the can (or home) of `action`, or brakes (SB, or
        a can that is gone: R_SB); then the hands move (hrc_sim's human model, noise from
        `randoms`). The model's arm obeys the planner's reactive shield: a blocked move is
        executed as SB (step_blocked says which rows). Rewards: R_t, R_goal for a can the arm
        takes, R_hum for a moving arm within D_hum of a hand or a hand touching the standing
        arm, R_obs within D_obs of the table or a can. The rules in detail: kernels.step,
        their one implementation.
        """
        next_states, rewards, obs, terminal, _ = self.step_blocked(states, action, randoms)
        return next_states, rewards, obs, terminal

    def step_blocked(self, states, action, randoms):
        """`step`, and (K,) bool: the rows whose move the shield executed as SB."""
        k = len(states)
        act = np.ascontiguousarray(np.broadcast_to(np.asarray(action, dtype=np.int64), (k,)))
        h = self.n_humans
        if h:
            draws = prng.uniforms(randoms, DRAWS_PER_HAND * h).reshape(k, h, DRAWS_PER_HAND)
            noise = prng.normals(draws[:, :, :6]) * (self.p.human.noise * np.sqrt(self.p.dt))
            picks = np.ascontiguousarray(draws[:, :, 6])
        else:
            noise, picks = np.zeros((k, 0, 3)), np.zeros((k, 0))
        return kernels.step(np.ascontiguousarray(states, dtype=np.float64), act, noise, picks,
                            self._cols, self._human_cols, self._tables, self._step_params)

    def warm_up(self) -> float:
        """Compile (or load from numba's cache) every kernel the search uses, by stepping a
        made-up state once; returns the seconds it took. A planner node calls it before its
        first control step, which would otherwise wait for the compiler."""
        import time
        t0 = time.perf_counter()
        L = self.layout
        x = np.zeros((2, L.width))
        x[:, L.U] = x[:, L.V] = self.rm.goal_nodes[0]
        x[:, L.HEADING] = -1
        x[:, L.SPEED] = [0.0, 1.0]
        x[:, L.cans] = 1.0
        for h in range(self.n_humans):
            x[:, L.hand(h)] = self.starts[h]
        self.shield_filter(x, np.zeros(2, dtype=np.int64))   # the step
        self.observe(x)
        self.leaf_lower_bound(x)
        self.upper_bound(x)
        self.default_action(x)
        return time.perf_counter() - t0

    def shield_filter(self, states, actions):
        """The actions the shield lets through (each blocked move becomes SB), judged on one
        fixed draw of the hands' motion (random numbers 0.5), so the verdict is reproducible."""
        actions = np.broadcast_to(np.asarray(actions, dtype=np.int64), (len(states),)).copy()
        if self.n_humans == 0:
            return actions
        blocked = self.step_blocked(states, actions, np.full(len(states), 0.5))[4]
        actions[blocked] = self.brake_action
        return actions

    def observe(self, states):
        """Grid cells of the end effector and every hand, and the remaining cans, as one code."""
        return kernels.observe(np.ascontiguousarray(states, dtype=np.float64), self._cols,
                               self._human_cols, self.rm.ee, self._obs_mult, self.p.obs_grid)

    # -- bounds and default policy ---------------------------------------------------------
    def steps_to_goals(self, states):
        """(K, G) control steps to reach each can along its roadmap path from where the arm is."""
        return self._steps(states, with_ramp=False)

    def arrival_steps(self, states):
        """(K, G) control steps to each can from the arm's place *and speed*.

        steps_to_goals at full speed, plus the steps lost ramping up to full speed; a can
        whose path turns back on the current edge first needs the arm to stop. Used by the
        rollout policy and the leaf value so that a change of target costs what it costs the
        real arm (the upper bound keeps the optimistic steps_to_goals).
        """
        return self._steps(states, with_ramp=True)

    def _steps(self, states, with_ramp):
        u, v, s = self.arm_position(states)
        return kernels.steps_to_goals(u, v, np.ascontiguousarray(s),
                                      np.ascontiguousarray(states[:, self.layout.SPEED]),
                                      self._time_to_cans, self.rm.nodes, self.rm.vmax, self.p.dt,
                                      self.accel_per_step, with_ramp)

    def default_action(self, states, depth=0, groups=None):
        """The paper's rollout policy: follow the roadmap to a can, stop while a hand is near.

        The can is the one the arm reaches soonest, skipping the can nearest each hand when
        another is left; the arm brakes while any hand is within D_far. Uses only observed
        quantities (arm, hands, remaining cans), never a hidden goal.
        """
        remaining = self.remaining(states)
        steps = np.where(remaining, self.arrival_steps(states), np.inf)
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
        counts every can the robot could still take. With a reward for the people's cans,
        each person may also take a can from the next step on and one every
        person_gap_steps after it: the bound is the n best of all those takes, n the cans left.
        """
        return kernels.takes_upper_bound(
            self.steps_to_goals(states), np.ascontiguousarray(self.remaining(states)),
            float(self.min_goal_gap_steps), self.person_gap_steps.astype(np.float64),
            self.p.rewards.goal, self.p.rewards.person_goal if self.n_humans else 0.0,
            self.discount)

    def leaf_lower_bound(self, states):
        """The rollout policy's plan value (race_value), less the danger the leaf is already in.

        A leaf whose arm moves within D_hum of a hand, or touches one, pays R_hum now, as
        every action from it would; without this term the leaf estimate could sit above its
        children's upper bounds and end the search after one trial.
        """
        value = self.race_value(states)
        if self.n_humans:
            clearance = self.min_hand_distance(states)
            moving = states[:, self.layout.SPEED] > 0
            danger = (moving & (clearance < self.p.d_hum)) | (clearance < self.p.contact_margin)
            value = value + np.where(danger, self.p.rewards.human, 0.0)
        return value

    lower_bound = leaf_lower_bound   # DESPOT's leaf value: no simulated rollouts

    def race_value(self, states, cans_ahead: int = 4):
        """Value of the rollout policy's plan, computed instead of simulated.

        The arm visits the remaining cans nearest-first along the roadmap (a plan that uses
        only observed quantities); with the rule commit_heading it first finishes the can it
        heads for. Each human races for its current goal in a straight line at its model speed;
        a can the human reaches first is lost to the arm, which waits until the hand has
        lingered and carried its can D_far away (the shield does not let it move near the hand)
        and then goes on from that can's grasp node. The first `cans_ahead` cans of the plan
        are counted, with R_t for every step until the last of them. Interactions near the
        hand are left to the tree, which simulates them step by step, so this is an estimate
        of the rollout value, not a strict bound; it costs one pass over the plan's cans
        instead of a rollout.
        """
        k = len(states)
        goals = states[:, self._goal_cols].astype(np.int64).reshape(k, self.n_humans)
        # int(): numpy compares an array with a plain int several microseconds faster
        reaching = ((states[:, self._phase_cols].reshape(k, self.n_humans) == int(Phase.REACH))
                    & (goals >= 0))
        hands = np.ascontiguousarray(states[:, self._hand_cols].reshape(k, self.n_humans, 3))
        if self.p.rewards.person_goal > 0:
            return kernels.team_value(
                self.arrival_steps(states), np.ascontiguousarray(self.remaining(states)),
                states[:, self.layout.HEADING].astype(np.int64), goals,
                states[:, self._phase_cols].astype(np.int64).reshape(k, self.n_humans),
                np.ascontiguousarray(states[:, self._phase_cols + 1]).reshape(k, self.n_humans),
                hands, self.rm.goal_points, self.goal_to_goal_steps, self.dropoffs,
                self._reach_steps, self._race_params, self._sched_t, self._sched_can,
                np.ascontiguousarray(states[:, self.layout.step_col]),
                np.ascontiguousarray(self.ee_position(states)), self._tables.replay)
        return kernels.race_value(
            self.arrival_steps(states), np.ascontiguousarray(self.remaining(states)),
            states[:, self.layout.HEADING].astype(np.int64), goals, reaching, hands,
            self.rm.goal_points, self.goal_to_goal_steps, self._race_params, cans_ahead)

    # -- belief ----------------------------------------------------------------------------
    def initial_belief(self, rng, n):
        """The model has no prior of its own: the planner draws particles from what it
        observes (make_particles) and hands them to the search."""
        raise NotImplementedError("HrcModel: draw the particles with make_particles")

    def legal_actions(self, state=None):
        return range(self.num_actions)

    def recover_belief(self, rng, n, action, obs):
        return None

    def make_particles(self, rng, n, arm_uvs, hands, remaining, goal_probs, phases=None,
                       speed=0.0, heading=-1):
        """n particles: the observed arm (roadmap place, path speed fraction, the can it was
        heading for), hands and cans; each hand's hidden goal drawn from its goal belief
        (probabilities over can indices, zero for cans that are gone); `phases`, one Phase
        per hand (default: reaching)."""
        L = self.layout
        x = np.zeros((n, L.width))
        x[:, L.U], x[:, L.V], x[:, L.S] = arm_uvs
        x[:, L.SPEED] = speed
        x[:, L.HEADING] = heading
        rem = np.asarray(remaining, dtype=bool)
        x[:, L.cans] = rem
        for h in range(self.n_humans):
            x[:, L.hand(h)] = hands[h]
            probs = np.where(rem, np.asarray(goal_probs[h], dtype=np.float64), 0.0)
            if probs.sum() <= 0:
                probs = rem.astype(np.float64)
            if probs.sum() <= 0:
                x[:, L.goal(h)] = -1
                x[:, L.phase(h)] = Phase.IDLE
                continue
            x[:, L.goal(h)] = rng.choice(self.n_cans, size=n, p=probs / probs.sum())
            phase = Phase.REACH if phases is None else phases[h]
            x[:, L.phase(h)] = phase
            if phase == Phase.GRASP:
                # Resting at a can: it is that can, about to be taken.
                d = np.linalg.norm(self.rm.goal_points - np.asarray(hands[h], float), axis=1)
                x[:, L.goal(h)] = int(np.argmin(np.where(rem, d, np.inf)))
                x[:, L.timer(h)] = 0.5 * self.p.human.linger
        return x
