"""Compare components' outputs recomputed from a recorded run with the recorded ones. No rclpy.

Beliefs are matched by header stamp (a belief carries the stamp of the hand point it was
computed from, so the same input gives the same stamp in both runs); planner decisions by
nearest header stamp (the replayed planner runs on the bag's /clock), within half a control
period. Belief accuracy against /<h>/true_goal uses the header stamps as time for both.
"""
from __future__ import annotations

import numpy as np

from hrc_bag.bag import BagReader
from hrc_eval.bag_eval import belief_quality


def _stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def compare_beliefs(orig: list, new: list) -> dict:
    """orig, new: decoded GoalBelief messages (non-stale ones are compared)."""
    a = {_stamp_ns(m): m for m in orig if not m.stale}
    b = {_stamp_ns(m): m for m in new if not m.stale}
    common = sorted(set(a) & set(b))
    diffs, agree = [], []
    for s in common:
        pa = dict(zip(a[s].goal_ids, a[s].probabilities))
        pb = dict(zip(b[s].goal_ids, b[s].probabilities))
        ids = sorted(set(pa) | set(pb))
        if not ids:
            continue
        va = np.array([pa.get(g, 0.0) for g in ids])
        vb = np.array([pb.get(g, 0.0) for g in ids])
        diffs.append(float(np.max(np.abs(va - vb))))
        agree.append(ids[int(np.argmax(va))] == ids[int(np.argmax(vb))])
    return {"recorded": len(a), "replayed": len(b), "matched": len(common),
            "argmax_agreement": float(np.mean(agree)) if agree else None,
            "max_abs_diff": float(np.max(diffs)) if diffs else None,
            "mean_max_abs_diff": float(np.mean(diffs)) if diffs else None}


def compare_planner(orig: list, new: list, tolerance_s: float = 0.05) -> dict:
    """orig, new: decoded PlannerStatus messages."""
    ta = np.array([_stamp_ns(m) for m in orig], dtype=np.int64)
    order = np.argsort(ta)
    ta = ta[order]
    orig = [orig[i] for i in order]
    same, matched = [], 0
    for m in new:
        if not len(ta):
            break
        s = _stamp_ns(m)
        k = int(np.searchsorted(ta, s))
        cands = [j for j in (k - 1, k) if 0 <= j < len(ta)]
        j = min(cands, key=lambda j: abs(ta[j] - s))
        if abs(ta[j] - s) > tolerance_s * 1e9:
            continue
        matched += 1
        same.append((orig[j].action, orig[j].target_id) == (m.action, m.target_id))

    def times(ms):
        t = np.array([x.planning_time_s for x in ms], float)
        return {"p50_s": float(np.percentile(t, 50)) if t.size else None,
                "p99_s": float(np.percentile(t, 99)) if t.size else None}
    return {"recorded": len(orig), "replayed": len(new), "matched": matched,
            "decision_agreement": float(np.mean(same)) if same else None,
            "recorded_brakes": sum(1 for x in orig if x.action == "brake"),
            "replayed_brakes": sum(1 for x in new if x.action == "brake"),
            "recorded_planning_time": times(orig), "replayed_planning_time": times(new)}


def compare_bags(original: str, replay: str, humans: list[str], prefix: str = "/replay") -> dict:
    ra, rb = BagReader(original), BagReader(replay)
    out: dict = {"original": original, "replay": replay, "belief": {}, "planner": None}
    da = ra.decoded([t for t in ra.topics if t.endswith(("/goal_belief", "/true_goal"))
                     or t == "/planner/status"])
    db = rb.decoded([t for t in rb.topics if t.startswith(prefix)])
    for h in humans:
        a = [m for _, m in da.get(f"/{h}/goal_belief", [])]
        b = [m for _, m in db.get(f"{prefix}/{h}/goal_belief", [])]
        if not b:
            continue
        res = compare_beliefs(a, b)
        truth = [(_stamp_ns(m), m) for _, m in da.get(f"/{h}/true_goal", [])]
        if truth:
            for key, msgs in (("recorded_accuracy", a), ("replayed_accuracy", b)):
                dec = {f"/{h}/goal_belief": [(_stamp_ns(m), m) for m in msgs if not m.stale],
                       f"/{h}/true_goal": truth}
                end = max([s for s, _ in dec[f"/{h}/goal_belief"]] + [truth[-1][0]])
                q = belief_quality(dec, [h], min(truth[0][0], end), end, {})
                res[key] = q["accuracy"]
        out["belief"][h] = res
    pa = [m for _, m in da.get("/planner/status", [])]
    pb = [m for _, m in db.get(f"{prefix}/planner/status", [])]
    if pb:
        out["planner"] = compare_planner(pa, pb)
    return out


def comparison_markdown(c: dict) -> str:
    lines = [f"# Component replay of `{c['original']}`", "", f"Replayed outputs: `{c['replay']}`", ""]
    if c["belief"]:
        lines += ["| human | recorded | replayed | matched by stamp | argmax agreement | max abs diff "
                  "| accuracy recorded / replayed |", "|---|---|---|---|---|---|---|"]
        for h, r in c["belief"].items():
            f = lambda v: "-" if v is None else f"{v:.4g}"  # noqa: E731
            lines.append(f"| {h} | {r['recorded']} | {r['replayed']} | {r['matched']} | "
                         f"{f(r['argmax_agreement'])} | {f(r['max_abs_diff'])} | "
                         f"{f(r.get('recorded_accuracy'))} / {f(r.get('replayed_accuracy'))} |")
        lines.append("")
    p = c.get("planner")
    if p:
        f = lambda v: "-" if v is None else f"{v:.4g}"  # noqa: E731
        lines += ["| planner | recorded | replayed |", "|---|---|---|",
                  f"| decisions | {p['recorded']} | {p['replayed']} (matched {p['matched']}) |",
                  f"| same action and target | | {f(p['decision_agreement'])} |",
                  f"| brakes | {p['recorded_brakes']} | {p['replayed_brakes']} |",
                  f"| planning time p50 [s] | {f(p['recorded_planning_time']['p50_s'])} | "
                  f"{f(p['replayed_planning_time']['p50_s'])} |",
                  f"| planning time p99 [s] | {f(p['recorded_planning_time']['p99_s'])} | "
                  f"{f(p['replayed_planning_time']['p99_s'])} |", ""]
    return "\n".join(lines)
