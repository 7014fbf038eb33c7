"""Input checks every node applies the same way: header stamps and the hands' workspace."""
from __future__ import annotations

import math
from typing import Iterable, Sequence

import numpy as np


def stamp_reason(stamp: float, now: float, max_age: float, max_future: float,
                 last: float | None = None) -> str | None:
    """Why a header stamp is unusable, or None: `non_finite`, `stale_stamp` (older than
    `max_age` s), `future_stamp` (further ahead than `max_future` s), `out_of_order` (not
    after `last`, the last accepted stamp of the stream: duplicates included)."""
    if not math.isfinite(stamp):
        return "non_finite"
    if now - stamp > max_age:
        return "stale_stamp"
    if stamp - now > max_future:
        return "future_stamp"
    if last is not None and stamp <= last:
        return "out_of_order"
    return None


def workspace_box(table_center: Sequence[float], table_size: Sequence[float], margin: float,
                  height: float, floor: float | None = None,
                  points: Iterable[Sequence[float]] = (), point_margin: float = 0.1):
    """Where a hand may plausibly be: the table's box grown by `margin` on every side, up to
    `height` above the table top, down to `floor` when given (else the grown box's bottom),
    and grown further to hold every one of `points` (the humans' start and drop-off points)
    with `point_margin` around it. Returns (lo, hi) arrays."""
    c, s = np.asarray(table_center, float), np.asarray(table_size, float)
    lo = c - s / 2 - margin
    hi = c + s / 2 + margin
    hi[2] = c[2] + s[2] / 2 + height
    if floor is not None:
        lo[2] = floor
    for p in points:
        p = np.asarray(p, float)
        lo, hi = np.minimum(lo, p - point_margin), np.maximum(hi, p + point_margin)
    return lo, hi
