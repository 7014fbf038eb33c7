"""Counters of rejected inputs and watchdog firings, with one throttled log line per kind.

One key scheme in every node's /diagnostics: ``rejected.<input>.<reason>`` per rejected
message, ``watchdog.<input>`` per watchdog firing, and their totals ``rejected_total`` and
``watchdog_total``.
"""
from __future__ import annotations

import math
import time
from typing import Callable


class Rejections:
    """`reject("hand", "non_finite", "...")` counts ``rejected.hand.non_finite`` and logs at
    most once per `period` s per key (with how many were counted); `fire("belief", ...)`
    counts ``watchdog.belief``. `values()` is what goes into a DiagnosticStatus."""

    def __init__(self, log: Callable[[str], object], period: float = 2.0,
                 clock: Callable[[], float] = time.monotonic):
        self.log = log
        self.period = float(period)
        self.clock = clock
        self.counts: dict[str, int] = {}
        self._last_log: dict[str, float] = {}

    def _count(self, key: str, message: str) -> None:
        n = self.counts.get(key, 0) + 1
        self.counts[key] = n
        now = self.clock()
        if now - self._last_log.get(key, -math.inf) >= self.period:
            self._last_log[key] = now
            self.log(f"{message} [{key}: {n} so far]")

    def reject(self, source: str, reason: str, detail: str) -> None:
        self._count(f"rejected.{source}.{reason}", f"rejected {source}: {detail}")

    def fire(self, watchdog: str, detail: str) -> None:
        self._count(f"watchdog.{watchdog}", f"watchdog {watchdog}: {detail}")

    @property
    def rejected_total(self) -> int:
        return sum(v for k, v in self.counts.items() if k.startswith("rejected."))

    @property
    def watchdog_total(self) -> int:
        return sum(v for k, v in self.counts.items() if k.startswith("watchdog."))

    def values(self) -> dict:
        out = {"rejected_total": self.rejected_total, "watchdog_total": self.watchdog_total}
        out.update(sorted(self.counts.items()))
        return out


class Throttle:
    """At most one log line per key every `period` s, with the count of suppressed ones."""

    def __init__(self, period: float = 2.0, clock: Callable[[], float] = time.monotonic):
        self.period = period
        self.clock = clock
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def __call__(self, key: str, log: Callable[[str], object], message: str) -> bool:
        now = self.clock()
        if now - self._last.get(key, -math.inf) >= self.period:
            n = self._suppressed.pop(key, 0)
            text = message + (f" (+{n} similar suppressed)" if n else "")
            # rclpy keeps per-call-site state and refuses a second severity from one site:
            # each severity gets its own call here.
            name = getattr(log, "__name__", "")
            if name == "info":
                log(text)
            elif name in ("warning", "warn"):
                log(text)
            elif name == "error":
                log(text)
            else:
                log(text)
            self._last[key] = now
            return True
        self._suppressed[key] = self._suppressed.get(key, 0) + 1
        return False
