"""Offline evaluation of a recorded run: the experiment runner's metrics from a bag alone,
plus belief quality against the recorded ground truth. No rclpy.

The definitions are the runner's (hrc_eval.episode / hrc_sim.world): contacts are the world's
arm-hand CONTACT events, separation violations its SEPARATION_VIOLATION events, the minimum
separation is the world's own episode minimum from its /diagnostics (it measures against the
hand it holds at each physics step). Beside it, the same clearance is recomputed (hrc_prm's
`RobotModel.distance_to_sphere` of the recorded joint positions against the latest recorded
hand point, the scenario's hand radius; hands sit at the scenario's start points until their
first message, as in the world); joint states and hands are paired by their header stamps, and the
two differ where the world's steps and hand arrivals interleave differently. Brakes are planner decisions of kind "brake", a conflict is a
can taken by a human while it was the planner's current target, and decision times are the
planner's reported planning times. The per-episode record has the runner's `EpisodeResult`
fields, so `hrc_eval.experiments.aggregate` turns it into the runner's keys.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hrc_bag.bag import BagReader

REACH = 0               # hrc_msgs/HumanGoal.REACH
CONTACT, SEPARATION_VIOLATION = 0, 1
MOVING_SPEED = 1e-3     # rad/s, hrc_sim WorldParams.moving_speed

# topic -> what needs it (topics under a human are written with <h>)
NEEDED = {
    "/task_status": "completion time, cans per agent, conflicts",
    "/scene": "scenario, humans, can positions",
    "/safety/events": "contacts, separation violations",
    "/joint_states": "minimum separation, joint and end-effector plots",
    "/planner/status": "brakes, conflicts, decision times",
    "/<h>/hand": "minimum separation, hand path",
    "/<h>/goal_belief": "belief accuracy",
    "/<h>/true_goal": "belief accuracy (ground truth)",
}


@dataclass
class Evaluation:
    bag: str
    truncated: bool
    read_errors: list
    missing_topics: dict            # topic -> what it was needed for
    result: dict                    # EpisodeResult-shaped
    metrics: dict                   # the runner's keys + belief_accuracy + extras
    belief: dict
    series: dict = field(default_factory=dict)   # for the plots
    messages: list = field(default_factory=list)  # notes for the report


def _t(stamp_ns: int, t0: int) -> float:
    return (stamp_ns - t0) * 1e-9


def _stamp_ns(msg, log_ns: int) -> int:
    """A message's header stamp in ns, or the time it was recorded if it is unstamped. Joint
    states and hand points are paired by their stamps (when the world stepped, when the hand
    was measured): the recorder receives the two streams with latencies of their own."""
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return ns if ns > 0 else int(log_ns)


def evaluate_bag(path: str | Path, scenario: str | None = None) -> Evaluation:
    from hrc_eval.experiments import aggregate

    reader = BagReader(path)
    t0 = reader.start_ns or 0
    topics = set(reader.topics)
    notes: list[str] = []
    if reader.truncated:
        notes.append("the bag is truncated (its recorder did not finish the file: "
                     + "; ".join(reader.errors) + "); the readable part is evaluated")

    fixed = ["/task_status", "/scene", "/safety/events", "/joint_states", "/planner/status",
             "/diagnostics"]
    dec = reader.decoded([t for t in topics if t in fixed
                          or t.endswith(("/hand", "/goal_belief", "/true_goal"))])

    scenes = dec.get("/scene", [])
    humans: list[str] = []
    if scenes:
        humans = list(scenes[-1][1].human_ids)
    if not humans:
        humans = sorted({t.split("/")[1] for t in topics if t.endswith("/hand") and t.count("/") == 2})
    scen_name = scenario or (scenes[0][1].scenario if scenes else None)

    missing = {}
    for t, why in NEEDED.items():
        names = [t.replace("<h>", h) for h in humans] if "<h>" in t else [t]
        if "<h>" in t and not humans:
            names = [t.replace("<h>", "human")]
        for n in names:
            if n not in topics:
                missing[n] = why
    if missing:
        notes.append("the bag lacks " + ", ".join(sorted(missing)) + ": "
                     + "; ".join(f"{k} ({v})" for k, v in sorted(missing.items())))

    # --- task ------------------------------------------------------------------------------
    status = dec.get("/task_status", [])
    done = any(m.done for _, m in status)
    completion = next((float(m.elapsed_s) for _, m in status if m.done), None)
    cans_by_agent = {"robot": 0, **{h: 0 for h in humans}}
    if status:
        last = status[-1][1]
        for who in last.taken_by:
            cans_by_agent[who] = cans_by_agent.get(who, 0) + 1
    # --- planner ---------------------------------------------------------------------------
    planner = dec.get("/planner/status", [])
    algorithm = planner[0][1].algorithm if planner else "unknown"
    # A decision has a planning time; the control loop's own brakes (stale input, the model
    # still warming up, the graph not ready) have none and are not decisions.
    decided = [m for _, m in planner if m.planning_time_s > 0]
    decision_times = [float(m.planning_time_s) for m in decided]
    brakes = sum(1 for m in decided if m.action == "brake")
    conflicts = 0
    p_times = np.array([t for t, _ in planner], dtype=np.int64)
    prev_taken = 0
    for t, m in status:
        taken = list(zip(m.taken_ids, m.taken_by))
        for cid, who in taken[prev_taken:]:
            if who == "robot" or not planner:
                continue
            k = int(np.searchsorted(p_times, t, side="right")) - 1
            if k >= 0 and planner[k][1].target_id == cid:
                conflicts += 1
        prev_taken = max(prev_taken, len(taken))
    # --- safety events ---------------------------------------------------------------------
    events = dec.get("/safety/events", [])
    contact_ev = [m for _, m in events if m.kind == CONTACT]
    hand_contacts = sum(1 for m in contact_ev if m.agent_a in humans or m.agent_b in humans)
    violations = [(t, m) for t, m in events if m.kind == SEPARATION_VIOLATION]
    ev_list = [{"time": _t(t, t0), "kind": "contact" if m.kind == CONTACT else "separation_violation",
                "agent_a": m.agent_a, "agent_b": m.agent_b, "distance": float(m.distance),
                "detail": m.detail} for t, m in events if m.kind in (CONTACT, SEPARATION_VIOLATION)]

    # --- separation from joint states and hands ----------------------------------------------
    series: dict = {"t0_ns": t0}
    min_sep_joints = None
    sep_viol_joints = None
    joints = dec.get("/joint_states", [])
    sc = robot = None
    if scen_name:
        try:
            from hrc_prm.robot import RobotModel
            from hrc_prm.scenario import load_scenario
            sc = load_scenario(scen_name)
            robot = RobotModel.for_scenario(sc)
        except Exception as err:  # noqa: BLE001 - a bag from an unknown scenario file
            notes.append(f"scenario {scen_name!r} could not be loaded ({err}): no separation")
    hands = {h: dec.get(f"/{h}/hand", []) for h in humans}
    if joints:
        from hrc_prm.robot import JOINT_NAMES
        names0 = list(joints[0][1].name)
        order = [names0.index(n) for n in JOINT_NAMES] if set(JOINT_NAMES) <= set(names0) \
            else list(range(min(6, len(names0))))
        jt = np.array([_t(_stamp_ns(m, t), t0) for t, m in joints])
        q = np.array([[m.position[i] for i in order] for _, m in joints], dtype=float)
        v = np.array([[m.velocity[i] for i in order] if len(m.velocity) == len(m.name)
                      else [0.0] * len(order) for _, m in joints], dtype=float)
        series.update(joint_t=jt, joint_q=q, joint_names=list(JOINT_NAMES)[:q.shape[1]])
        if robot is not None and q.shape[1] == 6:
            series["ee"] = np.asarray(robot.fk_ee(q), dtype=float).reshape(-1, 3)
            starts = {h.id: np.asarray(h.start, float) for h in sc.humans}
            per_h = []
            moving = np.any(np.abs(v) > MOVING_SPEED, axis=1)
            sep_viol_joints = 0
            for h in humans:
                pts = hands.get(h, [])
                ht = np.array([_t(_stamp_ns(m, t), t0) for t, m in pts])
                hp = np.array([[m.point.x, m.point.y, m.point.z] for _, m in pts], float).reshape(-1, 3)
                k = np.searchsorted(ht, jt, side="right") - 1 if len(ht) else np.full(len(jt), -1)
                start = starts.get(h, hp[0] if len(hp) else np.zeros(3))
                centers = np.where((k >= 0)[:, None], hp[np.clip(k, 0, None)] if len(hp) else start,
                                   start)
                d = np.asarray(robot.distance_to_sphere(q, centers, float(sc.hand_radius)), float)
                per_h.append(d)
                series.setdefault("hand_t", {})[h] = ht
                series.setdefault("hand_p", {})[h] = hp
                inside = moving & (d < float(sc.distances.d_hum))
                sep_viol_joints += int(np.sum(inside[1:] & ~inside[:-1]) + (1 if inside[:1].any() else 0))
            if per_h:
                sep = np.min(np.vstack(per_h), axis=0)
                series.update(sep_t=jt, sep=sep, d_hum=float(sc.distances.d_hum))
                done_t = next((_t(t, t0) for t, m in status if m.done), None)
                in_episode = jt <= done_t if done_t is not None else np.ones(len(jt), bool)
                min_sep_joints = float(sep[in_episode].min()) if in_episode.any() else None
    # The world measures separation against the hand it holds at each physics step; the bag
    # pairs each joint state with the hand the recorder received last, whose latency differs
    # (under load by tens of ms, i.e. centimetres at hand speed). So the metric is the world's
    # own episode minimum from its /diagnostics, and the recomputation is reported beside it.
    world_min = world_min_separation(dec.get("/diagnostics", []))
    min_sep = world_min if world_min is not None else min_sep_joints
    if sc is not None:
        series["scenario"] = sc
    if scenes:
        series["cans"] = {o.id: (o.position.x, o.position.y) for o in scenes[0][1].objects}
        series["table"] = (scenes[0][1].table_pose.position, scenes[0][1].table_size)
    series["violations_t"] = [_t(t, t0) for t, _ in violations]

    # --- belief quality --------------------------------------------------------------------
    belief = belief_quality(dec, humans, t0, reader.end_ns or t0, series)

    duration = ((reader.end_ns or t0) - t0) * 1e-9
    costs = person_costs(dec.get("/diagnostics", []))
    result = {
        "config": {"algorithm": algorithm, "scenario": scen_name, "bag": str(path)},
        "done": bool(done), "completion_time_s": completion, "cans_by_agent": cans_by_agent,
        "contacts": hand_contacts, "contacts_scene": len(contact_ev) - hand_contacts,
        "separation_violations": len(violations), "min_separation_m": min_sep,
        "brakes": brakes, "conflicts": conflicts, "decisions": len(decision_times),
        "decision_times_s": decision_times, "events": ev_list, "wall_time_s": duration,
        **costs,
    }
    metrics = dict(aggregate([result])[algorithm])
    metrics.update({
        "belief_accuracy": belief["accuracy"],
        "belief": belief,
        "algorithm": algorithm, "scenario": scen_name, "bag": str(path),
        "truncated": reader.truncated, "missing_topics": sorted(missing),
        "duration_s": duration, "contacts_scene": result["contacts_scene"],
        "separation_violations_from_joints": sep_viol_joints,
        "min_separation_from_joints_m": min_sep_joints,
        "decisions": len(decision_times),
        "decision_time_mean_s": float(np.mean(decision_times)) if decision_times else None,
        "decision_time_max_s": float(np.max(decision_times)) if decision_times else None,
        "message_counts": {t.name: t.count for t in reader.topics.values()},
    })
    if not costs:    # no human node diagnostics in the bag: what the person lost is unknown
        metrics.update({k: None for k in metrics if k.startswith("human_")})
    return Evaluation(str(path), reader.truncated, list(reader.errors), missing, result, metrics,
                      belief, series, notes)


PERSON_COSTS = {"lost_s": "human_lost_s", "waited_s": "human_waited_s",
                "slowed_s": "human_slowed_s", "rechosen": "human_rechosen",
                "avoided": "human_avoided"}


def person_costs(diagnostics: list) -> dict:
    """What the robot cost the people, summed over them, as the runner's EpisodeResult names
    it (human_lost_s, ...): from the human node's last /diagnostics (`<h>.lost_s`, ...);
    {} when the bag holds none."""
    last = None
    for _, arr in diagnostics:
        for st in arr.status:
            if st.name == "hrc_sim/human":
                last = {kv.key: kv.value for kv in st.values}
    if last is None:
        return {}
    out = {name: 0.0 for name in PERSON_COSTS.values()}
    for key, value in last.items():
        field = PERSON_COSTS.get(key.rsplit(".", 1)[-1]) if "." in key else None
        if field is not None:
            try:
                out[field] += float(value)
            except ValueError:
                pass
    return out


def world_min_separation(diagnostics: list) -> float | None:
    """The world's running minimum separation at the end of the episode: from its first
    /diagnostics with nothing left on the table (the world sends one at that step), else from
    its last; None when the bag holds no world diagnostics."""
    values = []
    for _, arr in diagnostics:
        for st in arr.status:
            if st.name == "hrc_sim/world":
                values.append({kv.key: kv.value for kv in st.values})
    final = next((v for v in values if v.get("remaining") == "0"), values[-1] if values else None)
    try:
        x = float(final["min_separation_m"]) if final else None
    except (KeyError, ValueError):
        return None
    return x if x is not None and math.isfinite(x) else None


def belief_quality(dec: dict, humans: list, t0: int, t_end: int, series: dict) -> dict:
    """Accuracy of the most likely goal during reaches, per reach-progress decile, and the
    time to settle on the true goal per reach (None: it never settled within the reach)."""
    reaches, samples = [], []
    bins = np.zeros(10)
    hits = np.zeros(10)
    for h in humans:
        truth = dec.get(f"/{h}/true_goal", [])
        beliefs = dec.get(f"/{h}/goal_belief", [])
        series.setdefault("belief", {})[h] = [(_t(t, t0), list(m.goal_ids), list(m.probabilities))
                                              for t, m in beliefs]
        series.setdefault("truth", {})[h] = [(_t(t, t0), m.goal_id, int(m.phase)) for t, m in truth]
        if not truth or not beliefs:
            continue
        bt = np.array([t for t, _ in beliefs], dtype=np.int64)
        for k, (ts, g) in enumerate(truth):
            if int(g.phase) != REACH or not g.goal_id:
                continue
            te = truth[k + 1][0] if k + 1 < len(truth) else t_end
            i0, i1 = np.searchsorted(bt, ts, side="left"), np.searchsorted(bt, te, side="left")
            correct = []
            times = []
            for t, m in beliefs[i0:i1]:
                ids = list(m.goal_ids)
                if g.goal_id not in ids or not len(m.probabilities):
                    continue
                ok = ids[int(np.argmax(m.probabilities))] == g.goal_id
                correct.append(ok)
                times.append(t)
                frac = (t - ts) / max(te - ts, 1)
                b = min(int(frac * 10), 9)
                bins[b] += 1
                hits[b] += ok
            settle = None
            if correct:
                wrong = [j for j, ok in enumerate(correct) if not ok]
                if not wrong:
                    settle = (times[0] - ts) * 1e-9
                elif wrong[-1] + 1 < len(correct):
                    settle = (times[wrong[-1] + 1] - ts) * 1e-9
            reaches.append({"human": h, "goal": g.goal_id, "start_s": _t(ts, t0),
                            "duration_s": (te - ts) * 1e-9, "samples": len(correct),
                            "accuracy": float(np.mean(correct)) if correct else None,
                            "settle_time_s": settle})
            samples.extend(correct)
    settles = [r["settle_time_s"] for r in reaches if r["settle_time_s"] is not None]
    return {
        "accuracy": float(np.mean(samples)) if samples else None,
        "samples": len(samples),
        "reaches": reaches,
        "accuracy_by_reach_decile": [float(hits[i] / bins[i]) if bins[i] else None for i in range(10)],
        "settled_reaches": len(settles),
        "settle_time_mean_s": float(np.mean(settles)) if settles else None,
        "settle_time_median_s": float(np.median(settles)) if settles else None,
    }


# ------------------------------------------------------------------------------------------
# report


def _fmt(v, nd=3):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{nd}f}" if math.isfinite(v) else str(v)
    return str(v)


SUMMARY_KEYS = [
    ("done", "table cleared"), ("completion_time_mean_s", "completion time [s]"),
    ("cans_by_agent_mean", "cans by agent"), ("contacts", "arm-hand contacts"),
    ("separation_violations", "separation violations"), ("min_separation_m", "min separation [m]"),
    ("brakes_mean", "brakes"), ("conflicts_mean", "conflicts"),
    ("decision_time_p50_s", "decision time p50 [s]"), ("decision_time_p99_s", "decision time p99 [s]"),
    ("belief_accuracy", "belief accuracy (most likely = true goal, during reaches)"),
    ("human_lost_mean_s", "the person's time lost to the robot [s]"),
    ("human_waited_mean_s", "the person's time waiting for the arm [s]"),
    ("human_rechosen_mean", "the person's reaches re-chosen for the arm"),
]


def _summary_value(m: dict, k: str) -> str:
    """One SUMMARY_KEYS metric as text (per-agent dicts inline, done as yes/no)."""
    v = m.get(k)
    if isinstance(v, dict):
        v = ", ".join(f"{a} {_fmt(x, 0)}" for a, x in v.items())
    if k == "done":
        v = "yes" if v else "no"
    return _fmt(v)


def summary_lines(m: dict) -> list[str]:
    out = []
    for k, label in SUMMARY_KEYS:
        out.append(f"{label}: {_summary_value(m, k)}")
    b = m.get("belief") or {}
    out.append(f"belief settle time per reach: median {_fmt(b.get('settle_time_median_s'))} s, "
               f"{b.get('settled_reaches', 0)} of {len(b.get('reaches', []))} reaches settled")
    return out


def write_report(ev: Evaluation, out: Path) -> list[Path]:
    """out/report.md, out/metrics.json and the plots."""
    import json

    out.mkdir(parents=True, exist_ok=True)
    plots = plot(ev, out)
    m = ev.metrics
    (out / "metrics.json").write_text(json.dumps(m, indent=1, default=float))
    lines = [f"# Run report: {Path(ev.bag).name}", "",
             f"Bag `{ev.bag}`, scenario `{m.get('scenario')}`, planner `{m.get('algorithm')}`, "
             f"{m['duration_s']:.1f} s recorded.", ""]
    for n in ev.messages:
        lines += [f"> **Note:** {n}", ""]
    lines += ["| metric | value |", "|---|---|"]
    for k, label in SUMMARY_KEYS:
        lines.append(f"| {label} | {_summary_value(m, k)} |")
    b = ev.belief
    lines += [f"| belief: settle time median / mean [s] | {_fmt(b['settle_time_median_s'])} / "
              f"{_fmt(b['settle_time_mean_s'])} ({b['settled_reaches']} of {len(b['reaches'])} reaches) |",
              f"| separation violations recomputed from joints | {_fmt(m.get('separation_violations_from_joints'))} |",
              f"| min separation recomputed from joints [m] | {_fmt(m.get('min_separation_from_joints_m'))} |",
              "", "Belief accuracy by reach progress (deciles): "
              + ", ".join(_fmt(x, 2) for x in b["accuracy_by_reach_decile"]), ""]
    if b["reaches"]:
        lines += ["| human | goal | start [s] | duration [s] | accuracy | settle [s] |", "|---|---|---|---|---|---|"]
        for r in b["reaches"]:
            lines.append(f"| {r['human']} | {r['goal']} | {r['start_s']:.2f} | {r['duration_s']:.2f} | "
                         f"{_fmt(r['accuracy'], 2)} | {_fmt(r['settle_time_s'], 2)} |")
        lines.append("")
    for p in plots:
        lines += [f"![{p.stem}]({p.name})", ""]
    (out / "report.md").write_text("\n".join(lines))
    return [out / "report.md", out / "metrics.json", *plots]


def plot(ev: Evaluation, out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = ev.series
    paths = []
    beliefs = {h: b for h, b in (s.get("belief") or {}).items() if b}
    if beliefs:
        fig, axes = plt.subplots(len(beliefs), 1, figsize=(9, 3 * len(beliefs)), squeeze=False)
        for ax, (h, rows) in zip(axes[:, 0], beliefs.items()):
            ids = sorted({g for _, gs, _ in rows for g in gs})
            for g in ids:
                ax.plot([t for t, gs, _ in rows], [p[gs.index(g)] if g in gs else np.nan
                                                   for _, gs, p in rows], lw=1, label=g)
            truth = s.get("truth", {}).get(h, [])
            for k, (t, g, ph) in enumerate(truth):
                if ph == REACH and g:
                    te = truth[k + 1][0] if k + 1 < len(truth) else rows[-1][0]
                    ax.axvspan(t, te, color="0.9", zorder=0)
                    ax.text(t, 1.02, g, fontsize=7)
            ax.set_ylim(0, 1.08)
            ax.set_ylabel(f"P(goal), {h}")
            ax.legend(fontsize=7, ncol=6, loc="lower right")
        axes[-1, 0].set_xlabel("time [s] (grey: reach, labelled with the true goal)")
        fig.tight_layout()
        paths.append(_save(fig, out / "belief.png"))
    if "sep" in s:
        fig, ax = plt.subplots(figsize=(9, 3))
        ax.plot(s["sep_t"], s["sep"], lw=1, label="arm-hand clearance")
        ax.axhline(s["d_hum"], color="r", ls="--", lw=0.8, label=f"D_hum = {s['d_hum']:.2f} m")
        for t in s.get("violations_t", []):
            ax.axvline(t, color="r", lw=0.5, alpha=0.6)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("separation [m]")
        ax.legend(fontsize=8)
        fig.tight_layout()
        paths.append(_save(fig, out / "separation.png"))
    if "joint_q" in s:
        fig, ax = plt.subplots(figsize=(9, 3))
        for i, n in enumerate(s["joint_names"]):
            ax.plot(s["joint_t"], s["joint_q"][:, i], lw=1, label=n)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("position [rad]")
        ax.legend(fontsize=7, ncol=3)
        fig.tight_layout()
        paths.append(_save(fig, out / "joints.png"))
    dts = ev.result.get("decision_times_s") or []
    if dts:
        fig, ax = plt.subplots(figsize=(6, 3))
        ax.hist(1e3 * np.asarray(dts), bins=30, color="C2")
        for q, ls in ((50, "-"), (99, "--")):
            ax.axvline(1e3 * np.percentile(dts, q), color="k", ls=ls, lw=0.8, label=f"p{q}")
        ax.set_xlabel("planning time per decision [ms]")
        ax.set_ylabel("decisions")
        ax.legend(fontsize=8)
        fig.tight_layout()
        paths.append(_save(fig, out / "planning.png"))
    if "ee" in s or s.get("hand_p"):
        fig, ax = plt.subplots(figsize=(6, 6))
        if "table" in s:
            c, size = s["table"]
            ax.add_patch(plt.Rectangle((c.x - size.x / 2, c.y - size.y / 2), size.x, size.y,
                                       fc="#e8dcc8", ec="0.5"))
        for cid, (x, y) in (s.get("cans") or {}).items():
            ax.add_patch(plt.Circle((x, y), 0.03, color="#c33"))
            ax.text(x + 0.035, y, cid, fontsize=7)
        if "ee" in s:
            ax.plot(s["ee"][:, 0], s["ee"][:, 1], lw=1, color="C0", label="end effector")
        for i, (h, hp) in enumerate((s.get("hand_p") or {}).items()):
            if len(hp):
                ax.plot(hp[:, 0], hp[:, 1], lw=1, color=f"C{i + 1}", label=f"hand {h}")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(fontsize=8)
        ax.set_title("top-down view (world frame)")
        fig.tight_layout()
        paths.append(_save(fig, out / "map.png"))
    return paths


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def comparison_table(evals: list[Evaluation]) -> str:
    head = ("bag", "planner", "done", "time [s]", "robot cans", "contacts", "sep.viol",
            "min sep [m]", "brakes", "conflicts", "dec p50 [ms]", "dec p99 [ms]", "belief acc.")
    rows = [f"| {' | '.join(head)} |", "|" + "---|" * len(head)]
    for ev in evals:
        m = ev.metrics
        ms = lambda v: "-" if v is None else f"{1e3 * v:.1f}"  # noqa: E731
        rows.append("| " + " | ".join([
            Path(ev.bag).name + (" (truncated)" if ev.truncated else ""), str(m.get("algorithm")),
            str(m["done"]), _fmt(m["completion_time_mean_s"], 2),
            _fmt(m["cans_by_agent_mean"].get("robot"), 0), str(m["contacts"]),
            str(m["separation_violations"]), _fmt(m["min_separation_m"]), _fmt(m["brakes_mean"], 0),
            _fmt(m["conflicts_mean"], 0), ms(m["decision_time_p50_s"]), ms(m["decision_time_p99_s"]),
            _fmt(m["belief_accuracy"], 3)]) + " |")
    return "\n".join(rows)
