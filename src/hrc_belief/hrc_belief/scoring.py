"""Replaying episodes through estimators and scoring beliefs (shared by calibration and evaluation).

Trackers (GoalInference with given parameters) are replayed and their probabilities recorded
as they are. The baselines are reduced to a feature matrix F (one row per scored step, one
column per goal on the table) whose belief is softmax(k F): for the nearest-goal baseline
F = -|g - p_t|; for the direction baseline F is the cosine between the hand's windowed
velocity and g - p_t; and "ioc", the paper's fixed-beta belief, F = -(d_t - d_0) of the
shipped tracker's reach (calibration fits its beta). A scale k is fitted by maximum likelihood
(the mean log-loss is convex in k). Only REACH steps are scored: during grasp and carry the
hand's goal is not on the table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from .goal_inference import GoalInference, InferenceParams
from .reach_model import REACH


@dataclass
class Scored:
    """Scored REACH steps of many episodes; goal columns padded to the widest table."""

    features: dict[str, list] = field(default_factory=lambda: {
        "ioc": [], "nearest": [], "direction": []})
    probs: dict[str, list] = field(default_factory=dict)   # tracker name -> rows
    mask: list = field(default_factory=list)          # True where a goal column exists
    true_index: list = field(default_factory=list)
    reach: list = field(default_factory=list)         # reach number (global)
    t_in_reach: list = field(default_factory=list)    # s since the reach started
    progress: list = field(default_factory=list)      # fraction of the reach's path covered
    n_reaches: int = 0

    def arrays(self):
        width = max((len(m) for m in self.mask), default=0)

        def pad(rows, fill):
            out = np.full((len(rows), width), fill, dtype=float)
            for i, r in enumerate(rows):
                out[i, :len(r)] = r
            return out

        feats = {k: pad(v, 0.0) for k, v in self.features.items()}
        feats.update({f"probs:{k}": pad(v, 0.0) for k, v in self.probs.items()})
        mask = pad(self.mask, 0.0).astype(bool)
        return (feats, mask, np.array(self.true_index, dtype=int), np.array(self.reach, dtype=int),
                np.array(self.t_in_reach), np.array(self.progress))


def replay(episodes, params: InferenceParams, window_s: float = 0.3,
           variants: dict[str, InferenceParams] | None = None) -> Scored:
    """Run the tracker over every step of every episode, record features at REACH steps.

    The tracker's probabilities are recorded as "tracker" (arrays(): "probs:tracker"), and
    those of every extra tracker in `variants` under its name. window_s is the velocity
    window of the direction baseline.
    """
    out = Scored()
    variants = dict(variants or {})
    out.probs = {name: [] for name in ("tracker", *variants)}
    for ep in episodes:
        est = GoalInference(params)
        others = {name: GoalInference(prm) for name, prm in variants.items()}
        pos = dict(zip(ep.goal_ids, ep.goals))
        current = None
        history: list = []                # (t, p) for the direction baseline's window
        reach_start_t = reach_start_p = None
        prev_phase = prev_goal = None
        for k in range(len(ep.t)):
            t, p, phase, goal = float(ep.t[k]), ep.hand[k], int(ep.phase[k]), ep.goal[k]
            if ep.remaining[k] != current:
                current = ep.remaining[k]
                xyz = np.array([pos[g] for g in current]).reshape(-1, 3)
                est.set_goals(list(current), xyz)
                for o in others.values():
                    o.set_goals(list(current), xyz)
            if phase == REACH and (prev_phase != REACH or goal != prev_goal):
                out.n_reaches += 1
                # the reach starts at the previous point (where the hand was when it set off)
                reach_start_t = float(ep.t[k - 1]) if k else t
                reach_start_p = ep.hand[k - 1] if k else p
            est.update(t, p)
            for o in others.values():
                o.update(t, p)
            history.append((t, p))
            while len(history) > 2 and t - history[1][0] >= window_s:
                history.pop(0)
            prev_phase, prev_goal = phase, goal
            if phase != REACH or goal not in current:
                continue
            g = est.goals
            dist = np.linalg.norm(g - p, axis=1)
            v = p - history[0][1]
            to_goal = g - p
            denom = np.linalg.norm(v) * np.maximum(np.linalg.norm(to_goal, axis=1), 1e-9)
            cos = (to_goal @ v) / denom if np.linalg.norm(v) > 1e-9 else np.zeros(len(g))
            out.features["ioc"].append(-est.excess)
            out.probs["tracker"].append(est.probabilities)
            for name, o in others.items():
                out.probs[name].append(o.probabilities)
            out.features["nearest"].append(-dist)
            out.features["direction"].append(cos)
            out.mask.append(np.ones(len(g), dtype=bool))
            out.true_index.append(est.goal_ids.index(goal))
            out.reach.append(out.n_reaches - 1)
            out.t_in_reach.append(t - reach_start_t)
            g_true = pos[goal]
            d_start = float(np.linalg.norm(g_true - reach_start_p))
            out.progress.append(1.0 - float(np.linalg.norm(g_true - p)) / max(d_start, 1e-9))
    return out


def probabilities(F: np.ndarray, mask: np.ndarray, k: float) -> np.ndarray:
    logits = np.where(mask, k * F, -np.inf)
    logits -= logits.max(axis=1, keepdims=True)
    e = np.exp(logits)
    return e / e.sum(axis=1, keepdims=True)


def mean_log_loss(F: np.ndarray, mask: np.ndarray, true: np.ndarray, k: float) -> float:
    """Mean over steps of -log P(true goal) under softmax(k F), by log-sum-exp."""
    logits = np.where(mask, k * F, -np.inf)
    m = logits.max(axis=1, keepdims=True)
    lse = m[:, 0] + np.log(np.exp(logits - m).sum(axis=1))
    return float(np.mean(lse - logits[np.arange(len(true)), true]))


def fit_scale(F: np.ndarray, mask: np.ndarray, true: np.ndarray, upper: float = 200.0) -> float:
    """Maximum-likelihood k >= 0 (a bounded 1-D convex problem)."""
    res = minimize_scalar(lambda k: mean_log_loss(F, mask, true, k), bounds=(0.0, upper),
                          method="bounded", options={"xatol": 1e-4})
    return float(res.x)


def calibration(P: np.ndarray, true: np.ndarray, bins: int = 10) -> dict:
    """Expected calibration error of the most likely goal, and its reliability diagram.

    Steps are binned by the top probability (confidence; equal-width bins on [0, 1]); ECE is
    the step-weighted mean over bins of |accuracy - mean confidence|, where a step is right
    when the most likely goal (first one on a tie) is the true one.
    """
    if len(true) == 0:
        return {"ece": math.nan, "reliability": []}
    top = P.argmax(axis=1)
    conf = P[np.arange(len(true)), top]
    right = top == true
    which = np.minimum((conf * bins).astype(int), bins - 1)
    rows, ece = [], 0.0
    for b in range(bins):
        sel = which == b
        n = int(sel.sum())
        if n == 0:
            continue
        acc, c = float(right[sel].mean()), float(conf[sel].mean())
        ece += n / len(true) * abs(acc - c)
        rows.append({"lo": b / bins, "hi": (b + 1) / bins, "steps": n, "confidence": c,
                     "accuracy": acc})
    return {"ece": float(ece), "reliability": rows}


def decile_accuracy(correct: np.ndarray, progress: np.ndarray) -> list:
    """Accuracy in tenths of the reach's progress (fraction of the distance to the true goal
    covered, clipped to [0, 1]); NaN where a tenth has no step."""
    tenth = np.clip((np.clip(progress, 0.0, 1.0) * 10).astype(int), 0, 9)
    return [float(correct[tenth == d].mean()) if np.any(tenth == d) else math.nan
            for d in range(10)]


def metrics(P: np.ndarray, true: np.ndarray, reach: np.ndarray, t_in: np.ndarray,
            progress: np.ndarray, n_reaches: int) -> dict:
    """Accuracy over time, at half path and per tenth of the path, settle time, log-loss and
    calibration of one predictor's beliefs.

    A step counts as correct only when the true goal is strictly the most likely (ties, as
    under a uniform prior, are not). A reach settles at the first step after which it is
    correct until the end of the reach; reaches never correct at their last step do not settle.
    """
    p_true = P[np.arange(len(true)), true]
    others = P.copy()
    others[np.arange(len(true)), true] = -1.0
    correct = p_true > others.max(axis=1)
    half_ok, settle, settled = [], [], 0
    for r in range(n_reaches):
        idx = np.nonzero(reach == r)[0]
        if idx.size == 0:
            continue
        c = correct[idx]
        half = idx[progress[idx] >= 0.5]
        half_ok.append(bool(correct[half[0]]) if half.size else bool(c[-1]))
        if c[-1]:
            wrong = np.nonzero(~c)[0]
            first_ok = 0 if wrong.size == 0 else wrong[-1] + 1
            settle.append(float(t_in[idx[first_ok]]))
            settled += 1
    eps = 1e-300
    return {
        "time_accuracy": float(np.mean(correct)) if correct.size else math.nan,
        "half_path_accuracy": float(np.mean(half_ok)) if half_ok else math.nan,
        "settle_time_s": float(np.mean(settle)) if settle else math.nan,
        "settled_fraction": settled / max(len(half_ok), 1),
        "log_loss": float(np.mean(-np.log(np.maximum(p_true, eps)))) if p_true.size else math.nan,
        "reaches": len(half_ok),
        "steps": int(correct.size),
        "decile_accuracy": decile_accuracy(correct, progress),
        **calibration(P, true),
    }
