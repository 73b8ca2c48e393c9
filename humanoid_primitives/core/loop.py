"""Fixed-rate loops on wall-clock deadlines, and their timing statistics.

Both the simulator's realtime loop and the primitive executor's 1 kHz loop run on absolute
deadlines (``next += period``): a late tick is caught up by not sleeping, and a backlog over
``max_backlog_s`` (the machine was busy) is dropped and counted rather than raced through.
:class:`LoopTimer` also records, over a sliding window, every period between tick starts
and the compute time of every tick, for diagnostics.
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np

LATE_PERIOD_S = 0.002  # a period above this counts as late (twice the 1 kHz period)


class LoopTimer:
    """Deadlines and statistics of one fixed-rate loop with ``period_s``; call
    :meth:`tick_started` at the start of each tick, :meth:`tick_done` when its work is done
    and :meth:`sleep` to wait for the next deadline."""

    def __init__(self, period_s: float, max_backlog_s: float = 0.25, window: int = 60_000) -> None:
        if not period_s > 0:
            raise ValueError(f"period must be positive, got {period_s!r}")
        self.period_s = period_s
        self.max_backlog_s = max_backlog_s
        self.periods_s: deque[float] = deque(maxlen=window)
        self.compute_s: deque[float] = deque(maxlen=window)
        self.dropped_s = 0.0
        self.ticks = 0
        self._deadline: float | None = None
        self._tick_start: float | None = None

    def tick_started(self) -> None:
        now = time.perf_counter()
        if self._tick_start is not None:
            self.periods_s.append(now - self._tick_start)
        self._tick_start = now
        self.ticks += 1

    def tick_done(self) -> None:
        if self._tick_start is not None:
            self.compute_s.append(time.perf_counter() - self._tick_start)

    def sleep(self) -> None:
        """Wait until the next deadline (at once if it has passed)."""
        now = time.perf_counter()
        self._deadline = now + self.period_s if self._deadline is None else self._deadline + self.period_s
        delay = self._deadline - now
        if delay > 0:
            time.sleep(delay)
        elif delay < -self.max_backlog_s:
            self.dropped_s += -delay
            self._deadline = now

    def reset_statistics(self) -> None:
        self.periods_s.clear()
        self.compute_s.clear()

    def summary(self) -> dict:
        """Rate, share of late periods and compute time percentiles over the window
        (JSON-ready; None where nothing was measured yet)."""
        periods = np.fromiter(self.periods_s, float)
        compute = np.fromiter(self.compute_s, float) * 1e6
        measured = len(periods) > 0
        return {
            "ticks": self.ticks,
            "rate_hz": round(1.0 / float(periods.mean()), 2) if measured else None,
            "late_period_share": round(float((periods > LATE_PERIOD_S).mean()), 6) if measured else None,
            "period_max_ms": round(float(periods.max()) * 1e3, 3) if measured else None,
            "compute_p50_us": round(float(np.percentile(compute, 50)), 1) if len(compute) else None,
            "compute_p99_us": round(float(np.percentile(compute, 99)), 1) if len(compute) else None,
            "compute_max_us": round(float(compute.max()), 1) if len(compute) else None,
            "dropped_s": round(self.dropped_s, 4),
        }
