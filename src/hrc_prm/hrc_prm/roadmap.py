"""The joint-space probabilistic roadmap (the paper's section III-D) and its query API.

Nodes: the start (home) configuration, one top-grasp configuration per can, and uniform
random valid samples (joint limits, D_obs from table and cans, SELF_MARGIN from itself) up to
``n_prm``. Edges: each node is joined to its ``k`` nearest neighbours (Euclidean in joint
space) whose straight segment is certified collision-free along its whole length
(:mod:`hrc_prm.collision`); when some of the k nearest fail, the next k candidates are tried
so a node keeps up to k valid edges. Weights: the Euclidean joint-space length. The graph is
a networkx Graph; its connected components are reported, nodes outside the start's component
are dropped, and a goal that is not in it is an error. For every goal, Dijkstra gives the
distance and next hop from every node, stored as (G, N) arrays so the planner's queries are
array lookups.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass, field

import numpy as np

from .collision import ClearanceModel
from .robot import RobotModel
from .scenario import Scenario, scenario_digest

__all__ = ["Roadmap", "RoadmapError", "build_roadmap", "load_or_build", "build_hash",
           "build_params",
           "FORMAT_VERSION"]

FORMAT_VERSION = 1
DEFAULT_MIN_STEP = 1e-3     # rad: an interval not certified at this width counts as blocked


class RoadmapError(RuntimeError):
    """The roadmap cannot serve the task (e.g. a goal is not connected to the start)."""


@dataclass
class Roadmap:
    nodes: np.ndarray            # (N, 6) joint configurations
    ee: np.ndarray               # (N, 3) TCP position per node (world)
    indptr: np.ndarray           # (N + 1,) CSR adjacency
    indices: np.ndarray          # (2E,)
    weights: np.ndarray          # (2E,) joint-space length of each edge
    goal_ids: tuple              # (G,) can ids
    goal_nodes: np.ndarray       # (G,) node index of each can's grasp configuration
    start_node: int
    dist: np.ndarray             # (G, N) shortest-path length to goal g (inf: unreachable)
    next_hop: np.ndarray         # (G, N) next node toward goal g (-1 at the goal/unreachable)
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self._goal_lookup = {g: i for i, g in enumerate(self.goal_ids)}
        self._sq = np.einsum("ij,ij->i", self.nodes, self.nodes)

    # ------------------------------------------------------------------ sizes
    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_edges(self) -> int:
        return int(self.indices.shape[0] // 2)

    @property
    def hash(self) -> str:
        return self.meta.get("hash", "")

    # ------------------------------------------------------------------ queries
    def goal_index(self, can_id: str) -> int:
        """Row of ``can_id`` in dist/next_hop; KeyError naming the id if unknown."""
        try:
            return self._goal_lookup[can_id]
        except KeyError:
            raise KeyError(f"can id {can_id!r} is not a goal of this roadmap "
                           f"(goals: {', '.join(self.goal_ids)})") from None

    def nearest(self, q):
        """Index of the node nearest to q in joint space (int), or (M,) for (M, 6)."""
        q = np.asarray(q, float)
        if q.ndim == 1:
            d = self._sq - 2.0 * (self.nodes @ q)
            return int(np.argmin(d))
        d = self._sq[None, :] - 2.0 * (q @ self.nodes.T)
        return np.argmin(d, axis=1)

    def neighbors(self, i: int) -> np.ndarray:
        return self.indices[self.indptr[i]:self.indptr[i + 1]]

    def neighbor_weights(self, i: int) -> np.ndarray:
        return self.weights[self.indptr[i]:self.indptr[i + 1]]

    def next_toward(self, g_index: int, i: int) -> int:
        return int(self.next_hop[g_index, i])

    def distance_to(self, g_index: int, i: int) -> float:
        return float(self.dist[g_index, i])

    def ee_position(self, i: int) -> np.ndarray:
        return self.ee[i]

    def path_to_goal(self, g_index: int, i: int) -> np.ndarray:
        """Node indices from i to goal g along the stored next hops (inclusive)."""
        if not math.isfinite(self.dist[g_index, i]):
            raise RoadmapError(f"node {i} cannot reach goal {self.goal_ids[g_index]!r}")
        path = [int(i)]
        while path[-1] != self.goal_nodes[g_index]:
            path.append(int(self.next_hop[g_index, path[-1]]))
            if len(path) > self.n_nodes:
                raise RoadmapError("next_hop has a cycle (corrupt roadmap)")
        return np.array(path)

    def edge_path(self, i: int, j: int, resolution: float = 0.05) -> np.ndarray:
        """Configurations (M, 6) from node i to node j, at most ``resolution`` rad apart per
        joint, both ends included."""
        if resolution <= 0:
            raise ValueError("resolution must be > 0")
        a, b = self.nodes[i], self.nodes[j]
        m = max(2, int(math.ceil(np.abs(b - a).max() / resolution)) + 1)
        t = np.linspace(0.0, 1.0, m)[:, None]
        return a + t * (b - a)

    def edges(self) -> np.ndarray:
        """Undirected edges (E, 2) with i < j."""
        rows = np.repeat(np.arange(self.n_nodes), np.diff(self.indptr))
        m = rows < self.indices
        return np.stack([rows[m], self.indices[m]], axis=1)

    def to_networkx(self):
        import networkx as nx
        G = nx.Graph()
        G.add_nodes_from(range(self.n_nodes))
        e = self.edges()
        w = np.linalg.norm(self.nodes[e[:, 0]] - self.nodes[e[:, 1]], axis=1)
        G.add_weighted_edges_from(zip(e[:, 0].tolist(), e[:, 1].tolist(), w.tolist()))
        return G


def build_params(n_prm: int, k: int, seed: int, approach: str = "top",
                 min_step: float = DEFAULT_MIN_STEP) -> dict:
    """The build parameters that enter the cache hash."""
    return {"n_prm": int(n_prm), "k": int(k), "seed": int(seed), "approach": approach,
            "min_step": float(min_step)}


def build_hash(scenario: Scenario, robot: RobotModel, params: dict) -> str:
    """Cache key: scenario content, robot model and build parameters."""
    blob = json.dumps({"scenario": scenario_digest(scenario), "robot": robot.model_digest(),
                       "params": params, "format": FORMAT_VERSION}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def _bar(enabled, **kw):
    if not enabled:
        return None
    from tqdm import tqdm
    return tqdm(leave=False, dynamic_ncols=True, **kw)


def build_roadmap(scenario: Scenario, robot: RobotModel | None = None, n_prm: int = 1000,
                  k: int = 10, seed: int = 0, approach: str = "top",
                  min_step: float = DEFAULT_MIN_STEP, progress: bool = False,
                  log=None) -> Roadmap:
    """Build the roadmap (see the module docstring). Deterministic for a seed."""
    import networkx as nx
    from scipy.spatial import cKDTree

    say = log or (lambda *a, **kw: None)
    if n_prm < len(scenario.cans) + 2:
        raise ValueError(f"n_prm: must be at least the {len(scenario.cans)} goals + start + 1,"
                         f" got {n_prm}")
    if k < 1:
        raise ValueError(f"k: must be >= 1, got {k}")
    robot = robot or RobotModel.for_scenario(scenario)
    params = build_params(n_prm, k, seed, approach, min_step)
    t0 = time.perf_counter()
    timings = {}
    cm = ClearanceModel(robot, scenario)

    # -- fixed nodes: start and one grasp per can
    start = robot.home.copy()
    if cm.margins(start).min() < 0:
        raise RoadmapError("start (home) configuration is in collision in scenario "
                           f"{scenario.name!r}")
    goals = np.array([robot.ik_grasp(c, approach=approach, scenario=scenario)
                      for c in scenario.cans])
    timings["ik_s"] = time.perf_counter() - t0

    # -- random valid samples
    t1 = time.perf_counter()
    rng = np.random.default_rng(seed)
    need = n_prm - 1 - len(goals)
    samples = []
    have = 0
    drawn = 0
    bar = _bar(progress, total=need, desc="sample", unit="node")
    while have < need:
        batch = rng.uniform(robot.joint_lower, robot.joint_upper,
                            (max(256, int(1.5 * (need - have)) + 64), 6))
        drawn += batch.shape[0]
        ok = cm.margins(batch).min(axis=1) >= 0
        take = batch[ok][:need - have]
        samples.append(take)
        have += take.shape[0]
        if bar is not None:
            bar.update(take.shape[0])
        if drawn > 200 * n_prm:
            raise RoadmapError("could not sample enough valid configurations")
    if bar is not None:
        bar.close()
    nodes = np.concatenate([start[None], goals] + samples)
    margins = cm.margins(nodes)
    timings["sample_s"] = time.perf_counter() - t1

    # -- k nearest neighbours, certified edges
    t2 = time.perf_counter()
    n = nodes.shape[0]
    kk = min(2 * k, n - 1)
    tree = cKDTree(nodes)
    _, nbr = tree.query(nodes, k=kk + 1)
    nbr = nbr[:, 1:]                                     # (n, 2k) ranked candidates
    verdict = {}                                         # (i, j) i<j -> bool

    def check(pairs):
        pairs = [p for p in dict.fromkeys(pairs) if p not in verdict]
        if not pairs:
            return
        P = np.array(pairs, dtype=int)
        bar = _bar(progress, desc="edges", unit="round")
        cb = (lambda r, m: bar.update(1)) if bar is not None else None
        ok, st = cm.check_edges(nodes[P[:, 0]], nodes[P[:, 1]], margins[P[:, 0]],
                                margins[P[:, 1]], min_step=min_step, progress=cb)
        if bar is not None:
            bar.close()
        stats["evaluated"] += st["evaluated"]
        stats["checked"] += len(pairs)
        verdict.update(zip(map(tuple, P.tolist()), ok.tolist()))

    stats = {"evaluated": 0, "checked": 0}
    first = [(min(i, j), max(i, j)) for i in range(n) for j in nbr[i, :k]]
    check(first)
    short = [i for i in range(n)
             if sum(verdict[(min(i, j), max(i, j))] for j in nbr[i, :k]) < k]
    check([(min(i, j), max(i, j)) for i in short for j in nbr[i, k:kk]])
    chosen = set()
    for i in range(n):
        got = 0
        for j in nbr[i]:
            key = (min(i, int(j)), max(i, int(j)))
            if key in verdict and verdict[key]:
                chosen.add(key)
                got += 1
                if got == k:
                    break
    timings["edges_s"] = time.perf_counter() - t2

    # -- graph, components, per-goal shortest paths
    t3 = time.perf_counter()
    G = nx.Graph()
    G.add_nodes_from(range(n))
    E = np.array(sorted(chosen), dtype=int).reshape(-1, 2)
    W = np.linalg.norm(nodes[E[:, 0]] - nodes[E[:, 1]], axis=1)
    G.add_weighted_edges_from(zip(E[:, 0].tolist(), E[:, 1].tolist(), W.tolist()))
    comps = sorted(nx.connected_components(G), key=len, reverse=True)
    start_comp = nx.node_connected_component(G, 0)
    goal_nodes_all = np.arange(1, 1 + len(goals))
    cut = [scenario.cans[g - 1].id for g in goal_nodes_all if g not in start_comp]
    if cut:
        raise RoadmapError(f"goals not connected to the start: {', '.join(cut)} "
                           f"({len(comps)} components; try a larger n_prm or k)")
    keep = np.array(sorted(start_comp))                  # start (0) and goals stay first
    remap = -np.ones(n, dtype=int)
    remap[keep] = np.arange(keep.size)
    nodes_k = nodes[keep]
    Ek = remap[E]
    Ek = Ek[(Ek >= 0).all(axis=1)]
    Gk = nx.relabel_nodes(G.subgraph(keep), {int(o): int(remap[o]) for o in keep})
    N = keep.size
    goal_nodes = remap[goal_nodes_all]
    dist = np.full((len(goals), N), np.inf)
    next_hop = np.full((len(goals), N), -1, dtype=np.int32)
    bar = _bar(progress, total=len(goals), desc="dijkstra", unit="goal")
    for gi, gn in enumerate(goal_nodes):
        pred, d = nx.dijkstra_predecessor_and_distance(Gk, int(gn))
        idx = np.fromiter(d.keys(), dtype=int, count=len(d))
        dist[gi, idx] = np.fromiter(d.values(), dtype=float, count=len(d))
        for v, ps in pred.items():
            if ps:
                next_hop[gi, v] = min(ps)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    timings["graph_s"] = time.perf_counter() - t3

    # -- CSR (both directions, neighbours sorted)
    src = np.concatenate([Ek[:, 0], Ek[:, 1]])
    dst = np.concatenate([Ek[:, 1], Ek[:, 0]])
    order = np.lexsort((dst, src))
    src, dst = src[order], dst[order]
    indptr = np.zeros(N + 1, dtype=np.int64)
    np.add.at(indptr, src + 1, 1)
    indptr = np.cumsum(indptr)
    weights = np.linalg.norm(nodes_k[src] - nodes_k[dst], axis=1)
    build_s = time.perf_counter() - t0
    meta = {
        "hash": build_hash(scenario, robot, params),
        "scenario": scenario.name,
        "scenario_digest": scenario_digest(scenario),
        "model_digest": robot.model_digest(),
        "params": params,
        "format": FORMAT_VERSION,
        "components": len(comps),
        "component_sizes": [len(c) for c in comps[:10]],
        "sampled_nodes": int(n),
        "dropped_nodes": int(n - N),
        "edges_checked": stats["checked"],
        "edges_valid": int(sum(verdict.values())),
        "configurations_evaluated": stats["evaluated"],
        "timings": {k: round(v, 4) for k, v in timings.items()},
        "build_seconds": round(build_s, 4),
    }
    say(f"roadmap {scenario.name}: {N} nodes, {len(Ek)} edges, {len(comps)} components "
        f"({n - N} nodes outside the start's dropped), built in {build_s:.2f} s")
    return Roadmap(nodes=nodes_k, ee=robot.fk_ee(nodes_k), indptr=indptr,
                   indices=dst.astype(np.int32), weights=weights,
                   goal_ids=tuple(c.id for c in scenario.cans),
                   goal_nodes=goal_nodes.astype(np.int32), start_node=0, dist=dist,
                   next_hop=next_hop, meta=meta)


def load_or_build(scenario, robot: RobotModel | None = None, n_prm: int = 1000, k: int = 10,
                  seed: int = 0, cache_dir=None, force: bool = False, log=print,
                  progress: bool = False) -> Roadmap:
    """The cached roadmap for these inputs, built (and cached) when missing, stale or
    corrupt. See :mod:`hrc_prm.cache`."""
    from .cache import load_or_build as _lob
    return _lob(scenario, robot=robot, n_prm=n_prm, k=k, seed=seed, cache_dir=cache_dir,
                force=force, log=log, progress=progress)
