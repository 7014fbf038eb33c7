"""Decision makers of one control step: DESPOT (and its oracle variant) and the baselines.

Each planner turns what the robot observes (`PlannerInput`: joint angles, hand points,
remaining cans, goal beliefs) into a `Decision`: an action of the HRC model and the joint
way points that carry it out: the whole roadmap path to the target, at rest at every node,
timed by the motion law the model and the world's tracker share (kernels.rest_to_rest); a
brake is no way points at all, the world's own stop. No rclpy: the planner node and the
headless experiment runner call the same code.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from hrc_planner.despot.solver import Despot, DespotConfig
from hrc_planner.pomdp import kernels
from hrc_planner.pomdp.hrc_model import HrcModel, Phase

ALGORITHMS = ("despot", "predict_then_act", "greedy", "oracle", "clairvoyant")


@dataclass
class PlannerInput:
    q: np.ndarray                      # (6,) measured joint angles
    hands: list                        # per human: (3,) hand point, world frame
    remaining: np.ndarray              # (G,) bool over the model's can order
    goal_probs: list                   # per human: (G,) goal probabilities
    true_goals: list | None = None     # per human: can index (oracle only)
    qdot: np.ndarray | None = None     # (6,) measured joint velocities (None: at rest)
    hand_velocities: list | None = None  # per human: (3,) m/s from the last hand points
    # (H, R, 7) each person's next R control steps (clairvoyant only; HrcModel.set_replay)
    future: np.ndarray | None = None


@dataclass
class Decision:
    action: int
    kind: str                          # "move_to_goal" or "brake"
    target: int                        # can index, -1 for brake
    waypoints: np.ndarray              # (M, 6) joint positions (M = 0: stop)
    times: np.ndarray                  # (M,) seconds from now
    planning_time_s: float = 0.0
    stats: dict = field(default_factory=dict)


def align_to_now(waypoints, times, elapsed: float, min_gap: float = 1e-3):
    """A decision's trajectory `elapsed` seconds after the state it was planned from: times
    from then become times from now.

    Every way point stays (dropping one would cut a corner off the collision-checked edges);
    a way point already due is due at once, and the times stay strictly increasing. The
    world's tracker goes as fast as it may toward a way point that is late.
    """
    waypoints, times = np.asarray(waypoints, float), np.asarray(times, float)
    if len(times) == 0:
        return waypoints.copy(), times.copy()
    ahead = times - max(0.0, float(elapsed))
    out = np.empty_like(ahead)
    last = 0.0
    for k, t in enumerate(ahead):
        last = max(t, last + min_gap)
        out[k] = last
    return waypoints.copy(), out


class RoadmapLocator:
    """Where a measured configuration lies on the roadmap: (u, v, s), and its neighbours.

    The arm follows roadmap edges, so the measured joints are near a node or on an edge from
    the last node; the last answer is the hint that makes tracking O(degree).
    """

    def __init__(self, nodes, indptr, indices, tolerance=0.05):
        self.nodes = np.asarray(nodes)
        self.indptr = np.asarray(indptr)
        self.indices = np.asarray(indices)
        self.tol = tolerance
        self.last = None

    def neighbors(self, i):
        return self.indices[self.indptr[i]:self.indptr[i + 1]]

    def locate(self, q):
        q = np.asarray(q, dtype=np.float64)
        candidates = []
        if self.last is not None:
            candidates.extend(self.last[:2])
        d_all = np.linalg.norm(self.nodes - q, axis=1)
        nearest = int(np.argmin(d_all))
        candidates.append(nearest)
        best = (d_all[nearest], nearest, nearest, 0.0)
        for u in dict.fromkeys(int(c) for c in candidates):
            qu = self.nodes[u]
            nb = self.neighbors(u)
            if nb.size == 0:
                continue
            dv = self.nodes[nb] - qu
            ll = np.maximum(np.einsum("ij,ij->i", dv, dv), 1e-12)
            s = np.clip((dv @ (q - qu)) / ll, 0.0, 1.0)
            res = np.linalg.norm(qu + s[:, None] * dv - q, axis=1)
            j = int(np.argmin(res))
            if res[j] < best[0] - 1e-12:
                best = (res[j], u, int(nb[j]), float(s[j]))
        _, u, v, s = best
        if s >= 1.0 - 1e-6:
            u, s = v, 0.0
        if s <= 1e-6:
            v, s = u, 0.0
        self.last = (u, v, s)
        return u, v, s, float(best[0])


class Planner:
    """Common part: tracking the arm on the roadmap and turning actions into waypoints."""

    name = "base"

    def __init__(self, model: HrcModel, indptr, indices):
        self.model = model
        self.locator = RoadmapLocator(model.rm.nodes, indptr, indices)
        self.off_roadmap = 0
        self.heading = -1      # the can the last motion command went for

    def arm_state(self, q, qdot=None):
        """(u, v, s) on the roadmap, oriented along the measured motion, and the path speed
        as a fraction of the speed limits."""
        u, v, s, residual = self.locator.locate(q)
        if residual > self.locator.tol:
            self.off_roadmap += 1
        speed = 0.0
        if qdot is not None:
            qdot = np.asarray(qdot, dtype=float)
            speed = float(np.clip(np.max(np.abs(qdot) / self.model.rm.vmax), 0.0, 1.0))
            if u != v and float(np.dot(qdot, self.model.rm.nodes[v] - self.model.rm.nodes[u])) < 0:
                u, v, s = v, u, 1.0 - s
        return (u, v, s), speed

    def particles(self, inp, n, rng, probs=None):
        uvs, speed = self.arm_state(inp.q, inp.qdot)
        m = self.model
        live = self.heading == m.home_action or (0 <= self.heading < m.n_cans and inp.remaining[self.heading])
        heading = self.heading if live else -1
        if heading < 0 and speed > 0:
            heading = self._nearest_goal(uvs, inp.remaining)
        x = self.model.make_particles(rng, n, uvs, inp.hands, inp.remaining,
                                      probs if probs is not None else inp.goal_probs,
                                      phases=self.hand_phases(inp), speed=speed, heading=heading)
        return uvs, x

    def hand_phases(self, inp):
        """Each hand's phase as far as its motion tells: carrying when it moves toward its
        drop-off, grasping when it rests at a can, otherwise reaching (goal from the belief)."""
        m = self.model
        phases = []
        for h in range(m.n_humans):
            hand = np.asarray(inp.hands[h], float)
            vel = None if inp.hand_velocities is None else inp.hand_velocities[h]
            phase = Phase.REACH
            if vel is not None:
                vel = np.asarray(vel, float)
                speed = float(np.linalg.norm(vel))
                to_drop = m.dropoffs[h] - hand
                dd = float(np.linalg.norm(to_drop))
                if speed > 0.1 and dd > 0.05 and float(vel @ to_drop) > 0.9 * speed * dd:
                    phase = Phase.CARRY
                elif speed < 0.1:
                    near = np.linalg.norm(m.rm.goal_points - hand, axis=1) < 1.5 * m.p.d_g
                    if np.any(near & np.asarray(inp.remaining, bool)):
                        phase = Phase.GRASP
            phases.append(phase)
        return phases

    def _nearest_goal(self, uvs, remaining):
        steps = self.model.rm.dist[:self.model.n_cans, uvs[0]].copy()
        steps[~np.asarray(remaining, bool)] = np.inf
        return int(np.argmin(steps)) if np.isfinite(steps).any() else -1

    def waypoints(self, particle, action):
        """The roadmap path of `action` from the arm's place in `particle`: (nodes (M, 6),
        times (M,) s). Every node is a way point at rest, timed as the model moves the arm:
        the current edge from the arm's path speed (or, turning back, the stop and the way
        back), then rest to rest along each edge. A brake, or a target the arm is at, is no
        way points: the world's stop."""
        m = self.model
        rm = m.rm
        L = m.layout
        none = np.zeros((0, rm.nodes.shape[1])), np.zeros(0)
        if action == m.brake_action or action < 0 or action >= len(rm.goal_nodes):
            return none
        u, v = int(particle[L.U]), int(particle[L.V])
        s, f = float(particle[L.S]), float(particle[L.SPEED])
        alpha = rm.path_accel
        goal_node = int(rm.goal_nodes[action])
        w_len = float(np.linalg.norm(rm.nodes[v] - rm.nodes[u]))
        t_edge = float(rm.edge_time(u, v)) if u != v else 0.0
        times, path = [], []
        if u != v:
            fwd = (1.0 - s) * w_len + rm.dist[action, v]
            back = s * w_len + rm.dist[action, u]
            if back < fwd:
                # stop, then back from rest (kernels.steps_to_goals)
                stop = f / alpha if np.isfinite(alpha) and f > 0 else 0.0
                drift = f * f / (2 * alpha) if np.isfinite(alpha) else 0.0
                first, t = u, stop + float(kernels.rest_to_rest(s * t_edge + drift, alpha))
            else:
                first, t = v, float(kernels.to_rest_time((1.0 - s) * t_edge, f, alpha))
            path.append(first)
            times.append(t)
        else:
            first, t = u, 0.0
        node = first
        while node != goal_node:
            nxt = int(rm.next_hop[action, node])
            if nxt < 0:
                break
            t += float(rm.move_time(node, nxt))
            path.append(nxt)
            times.append(t)
            node = nxt
        if not path:
            return none
        return rm.nodes[path].copy(), np.maximum(np.asarray(times), 1e-3)

    def brake(self, q, t0, reason=""):
        n = np.asarray(q).size
        return Decision(self.model.brake_action, "brake", -1, np.zeros((0, n)), np.zeros(0),
                        time.perf_counter() - t0, {"reason": reason})

    def finish(self, action, particle, q, t0, stats=None):
        m = self.model
        pts, times = self.waypoints(particle, action)
        if action == m.brake_action:
            kind, target = "brake", -1
        elif action == m.home_action:
            kind, target = "retreat", -1
            self.heading = int(action)
        else:
            kind, target = "move_to_goal", int(action)
            self.heading = int(action)
        return Decision(int(action), kind, target, pts, times, time.perf_counter() - t0, stats or {})

    def stop(self, inp: PlannerInput, reason: str = "") -> Decision:
        """The brake without planning: the world's stop."""
        return self.brake(inp.q, time.perf_counter(), reason)

    def decide(self, inp: PlannerInput) -> Decision:
        raise NotImplementedError


class DespotPlanner(Planner):
    """DESPOT over the HRC model from particles drawn from the goal belief, its decision
    checked by the reactive shield (the model applies the same shield inside the search).

    With ``oracle=True`` the particles carry the human's true current goal instead: the
    reference for what not knowing the goal costs.
    """

    def __init__(self, model, indptr, indices, config: DespotConfig | None = None,
                 time_budget: float | None = 0.07, max_trials: int | None = None,
                 num_particles: int = 500, seed: int = 0, oracle: bool = False,
                 max_targets: int = 0, **kw):
        super().__init__(model, indptr, indices, **kw)
        self.shielded = 0
        self.name = "oracle" if oracle else "despot"
        self.oracle = oracle
        self.config = config or DespotConfig(num_scenarios=64, search_depth=40, pruning=0.0)
        self.solver = Despot(model, self.config)
        self.time_budget = time_budget
        self.max_trials = max_trials
        self.num_particles = num_particles
        self.rng = np.random.default_rng(seed)
        self.seed = seed
        self.max_targets = int(max_targets)

    def candidate_actions(self, state, remaining):
        """The actions this search considers: the nearest max_targets remaining cans by the
        arm's arrival steps, the can it heads for, the retreat and the brake (None: all).
        With many cans the tree's breadth is the decision time, and a far can is never the
        best next move while nearer ones are free."""
        m = self.model
        rem = np.flatnonzero(np.asarray(remaining, dtype=bool))
        if not self.max_targets or rem.size <= self.max_targets:
            return None
        steps = m.arrival_steps(state[None, :])[0]
        acts = set(rem[np.argsort(steps[rem], kind="stable")[:self.max_targets]].tolist())
        heading = int(state[m.layout.HEADING])
        if 0 <= heading < m.n_cans and remaining[heading]:
            acts.add(heading)
        if m.home_action is not None:
            acts.add(m.home_action)
        acts.add(m.brake_action)
        return np.array(sorted(acts), dtype=np.int64)

    def decide(self, inp: PlannerInput) -> Decision:
        t0 = time.perf_counter()
        m = self.model
        if not np.any(inp.remaining):
            return self.brake(inp.q, t0, "no cans left")
        probs = inp.goal_probs
        if self.oracle:
            probs = []
            for h in range(m.n_humans):
                p = np.zeros(m.n_cans)
                g = inp.true_goals[h] if inp.true_goals else -1
                if g is not None and 0 <= g < m.n_cans and inp.remaining[g]:
                    p[g] = 1.0
                probs.append(p)
        uvs, particles = self.particles(inp, self.num_particles, self.rng, probs)
        res = self.solver.search(particles, self.rng, time_budget=self.time_budget,
                                 max_trials=self.max_trials, start_time=t0,
                                 actions=self.candidate_actions(particles[0], inp.remaining))
        st = res.stats
        action = res.action
        if action < m.n_cans and not inp.remaining[action]:
            action = m.brake_action      # the model brakes on a can that is gone: say so
        action = self.shield_action(particles[0], action)
        stats = {"trials": st.trials, "scenarios": self.config.num_scenarios,
                 "tree_nodes": st.belief_nodes, "tree_depth": st.max_depth,
                 "root_lower": st.root_lower, "root_upper": st.root_upper,
                 "used_default": st.used_default, "shielded": action != res.action}
        return self.finish(action, particles[0], inp.q, t0, stats)

    def shield_action(self, state, action):
        """The reactive shield on the searched action, from the one observed present.

        The search sees the hand through K sampled futures and a few dozen trials; the shield
        (kernels.step: no approach within D_far, no motion within D_hum + shield_band unless
        the hand is about to touch the arm, no move the arm could not stop from outside D_hum)
        checks the decision against what is observed now, with the rules the model's search
        applied.
        """
        m = self.model
        if m.n_humans == 0:
            return action
        shielded = int(m.shield_filter(state[None, :], np.array([action]))[0])
        if shielded != action:
            self.shielded += 1
            action = shielded
        return action


class ClairvoyantPlanner(DespotPlanner):
    """DESPOT told every person's future: the bound of perfect prediction (the oracle knows
    only the current goals). The search replays `PlannerInput.future` (HrcModel.set_replay:
    the people's motion and takes in the tree, their scheduled takes in the leaf value);
    the headless runner fills it from the simulated people (hrc_sim's HumanModel.preview),
    so there is no live counterpart."""

    def __init__(self, model, indptr, indices, **kw):
        super().__init__(model, indptr, indices, oracle=True, **kw)
        self.name = "clairvoyant"

    def decide(self, inp: PlannerInput) -> Decision:
        if inp.future is None:
            return self.brake(inp.q, time.perf_counter(), "no future given")
        self.model.set_replay(inp.future)
        try:
            return super().decide(inp)
        finally:
            self.model.set_replay(None)


class GreedyPlanner(Planner):
    """The rollout policy alone: nearest can along the roadmap, stop while a hand is near."""

    name = "greedy"

    def decide(self, inp: PlannerInput) -> Decision:
        t0 = time.perf_counter()
        if not np.any(inp.remaining):
            return self.brake(inp.q, t0, "no cans left")
        _, x = self.particles(inp, 1, np.random.default_rng(0),
                              [np.asarray(inp.remaining, float)] * self.model.n_humans)
        return self.finish(int(self.model.default_action(x)[0]), x[0], inp.q, t0)


class PredictThenActPlanner(Planner):
    """The paper's demonstrated controller: predict, then act.

    The human's predicted straight path from the hand to its most likely goal is an obstacle:
    roadmap nodes whose arm comes within D_hum of that segment are removed, and the arm follows
    the shortest remaining path to the nearest can the human is not going for, replanned every
    step. It brakes when no such path exists.
    """

    name = "predict_then_act"

    def __init__(self, model, indptr, indices, weights, **kw):
        super().__init__(model, indptr, indices, **kw)
        self.n = len(model.rm.nodes)
        self.csr = (np.asarray(weights, float), np.asarray(indices), np.asarray(indptr))
        self.row_of = np.repeat(np.arange(self.n), np.diff(self.csr[2]))

    def _blocked_nodes(self, inp):
        m, rm = self.model, self.model.rm
        blocked = np.zeros(len(rm.nodes), dtype=bool)
        predicted_goals = []
        for h in range(m.n_humans):
            probs = np.where(inp.remaining, inp.goal_probs[h], 0.0)
            if probs.sum() <= 0:
                predicted_goals.append(-1)
                continue
            g = int(np.argmax(probs))
            predicted_goals.append(g)
            hand, goal = np.asarray(inp.hands[h], float), rm.goal_points[g]
            # Distance from every node's capsules to the predicted hand segment, sampled.
            samples = hand[None, :] + np.linspace(0, 1, 8)[:, None] * (goal - hand)[None, :]
            blocked |= rm.capsule_clearance(samples, m.p.hand_radius) < m.p.d_hum
        return blocked, predicted_goals

    def decide(self, inp: PlannerInput) -> Decision:
        t0 = time.perf_counter()
        m = self.model
        uvs, _ = self.arm_state(inp.q, inp.qdot)
        if not np.any(inp.remaining):
            return self.brake(inp.q, t0, "no cans left")
        blocked, predicted = self._blocked_nodes(inp)
        # The arm is on edge u -> v (a fraction s along it): a path may start at either end,
        # at the cost of the way there, so that a replanned path does not turn the arm back
        # to the node it left.
        u, v, s = uvs
        ends = [u] if u == v else [u, v]
        lead = [0.0] if u == v else [s * m.rm.edge_length(u, v), (1.0 - s) * m.rm.edge_length(u, v)]
        blocked[ends] = False
        keep = ~blocked
        w, ind, ptr = self.csr
        mask = keep[ind] & keep[self.row_of]
        pruned = csr_matrix((w[mask], (self.row_of[mask], ind[mask])), shape=(self.n, self.n))
        dist, pred = dijkstra(pruned, indices=ends, return_predecessors=True)
        dist = dist + np.asarray(lead)[:, None]
        goal_nodes = m.rm.goal_nodes[:m.n_cans]
        candidates = [c for c in range(m.n_cans)
                      if inp.remaining[c] and c not in predicted
                      and np.isfinite(dist[:, goal_nodes[c]].min())]
        if not candidates:
            _, x = self.particles(inp, 1, np.random.default_rng(0),
                                  [np.asarray(inp.remaining, float)] * m.n_humans)
            d = self.finish(m.brake_action, x[0], inp.q, t0)
            d.stats["reason"] = "no free path"
            return d
        c = min(candidates, key=lambda c: dist[:, goal_nodes[c]].min())
        e = int(np.argmin(dist[:, goal_nodes[c]]))
        # Path from that end to the goal node of c; way points at the speed limit along it.
        path = [int(goal_nodes[c])]
        while path[-1] != ends[e]:
            path.append(int(pred[e, path[-1]]))
        path = path[::-1]
        pts, times = self._follow(np.asarray(inp.q, float), inp.qdot, path)
        return Decision(int(c), "move_to_goal", int(c), pts, times, time.perf_counter() - t0,
                        {"predicted_goals": predicted})

    def _follow(self, q, qdot, path):
        """The pruned path's nodes as way points at rest, timed by the motion law from the
        arm's speed (the first leg from where it is to the path's first node after it)."""
        m = self.model
        rm = m.rm
        nodes = rm.nodes[path]
        if len(path) > 1 and np.linalg.norm(nodes[0] - q) < 1e-6:
            nodes, path = nodes[1:], path[1:]
        f = 0.0 if qdot is None else float(np.clip(np.max(np.abs(qdot) / rm.vmax), 0.0, 1.0))
        t = float(kernels.to_rest_time(float(np.max(np.abs(nodes[0] - q) / rm.vmax)), f,
                                       rm.path_accel))
        times = [t]
        for a, b in zip(path[:-1], path[1:]):
            t += float(rm.move_time(a, b))
            times.append(t)
        return nodes.copy(), np.maximum(np.asarray(times), 1e-3)


def make_planner(algorithm: str, model: HrcModel, roadmap, **kw) -> Planner:
    """Planner by name (one of ALGORITHMS) for a loaded hrc_prm Roadmap."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}")
    args = (model, roadmap.indptr, roadmap.indices)
    if algorithm in ("greedy", "predict_then_act"):
        kw.pop("max_targets", None)
    if algorithm == "greedy":
        return GreedyPlanner(*args)
    if algorithm == "predict_then_act":
        return PredictThenActPlanner(*args, roadmap.weights)
    if algorithm == "clairvoyant":
        return ClairvoyantPlanner(*args, **kw)
    return DespotPlanner(*args, oracle=(algorithm == "oracle"), **kw)
