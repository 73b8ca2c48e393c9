"""Fixed-rate loops on wall-clock deadlines, and their timing statistics.

Both the simulator's realtime loop and the primitive executor's 1 kHz loop run on absolute
deadlines (``next += period``): a late tick is caught up by not sleeping, and a backlog over
``max_backlog_s`` (the machine was busy) is dropped and counted rather than raced through.
:class:`LoopTimer` also counts, since the start, the ticks, the periods between tick starts
that were late (over :data:`LATE_PERIOD_S`) and the longest period, and keeps, for the last
``window`` ticks, two times for percentiles: the **compute** time, from the tick's start to
its output (:meth:`~LoopTimer.output_sent`), and the **work** time of the whole tick, which
also holds work done after the output (the executor's deferred refresh of its model-based
terms). In a loop that marks its outputs, a tick without one (the executor's, when no new
state came) counts in the work times only; in one that never does (the simulator's), compute
is the whole tick.

A loop thread beside rclpy's executor thread in one Python process competes for the GIL,
which by default changes hands only every 5 ms: :func:`prefer_loop_threads` shortens that.
"""

from __future__ import annotations

import sys
import time
from collections import deque

import numpy as np

LATE_PERIOD_S = 0.002  # a period above this counts as late (twice the 1 kHz period)
GIL_SWITCH_INTERVAL_S = 0.0002


def prefer_loop_threads() -> None:
    """Let a waiting thread take the GIL after 0.2 ms instead of 5 ms (process-wide)."""
    sys.setswitchinterval(min(sys.getswitchinterval(), GIL_SWITCH_INTERVAL_S))


class LoopTimer:
    """Deadlines and statistics of one fixed-rate loop with ``period_s``; call
    :meth:`tick_started` at the start of each tick, :meth:`tick_done` when its work is done
    and :meth:`sleep` to wait for the next deadline."""

    def __init__(self, period_s: float, max_backlog_s: float = 0.25, window: int = 10_000) -> None:
        if not period_s > 0:
            raise ValueError(f"period must be positive, got {period_s!r}")
        self.period_s = period_s
        self.max_backlog_s = max_backlog_s
        self.compute_s: deque[float] = deque(maxlen=window)
        self.work_s: deque[float] = deque(maxlen=window)
        self._output_at: float | None = None
        self._marks_output = False  # output_sent() was called at least once
        self.dropped_s = 0.0
        self.ticks = 0
        self.periods = 0
        self.late_periods = 0
        self.period_max_s = 0.0
        self.period_sum_s = 0.0
        self._deadline: float | None = None
        self._tick_start: float | None = None

    def tick_started(self) -> None:
        now = time.perf_counter()
        if self._tick_start is not None:
            period = now - self._tick_start
            self.periods += 1
            self.period_sum_s += period
            self.late_periods += period > LATE_PERIOD_S
            self.period_max_s = max(self.period_max_s, period)
        self._tick_start = now
        self.ticks += 1

    def output_sent(self) -> None:
        """The tick's output is out: its compute time ends here."""
        self._output_at = time.perf_counter()
        self._marks_output = True

    def tick_done(self) -> None:
        now, output_at, self._output_at = time.perf_counter(), self._output_at, None
        if self._tick_start is not None:
            if output_at is not None:
                self.compute_s.append(output_at - self._tick_start)
            elif not self._marks_output:
                self.compute_s.append(now - self._tick_start)
            self.work_s.append(now - self._tick_start)

    def next_deadline(self) -> float:
        """The ``time.perf_counter()`` at which the next tick is due (a backlog over
        ``max_backlog_s`` is dropped and counted)."""
        now = time.perf_counter()
        self._deadline = now + self.period_s if self._deadline is None else self._deadline + self.period_s
        if self._deadline < now - self.max_backlog_s:
            self.dropped_s += now - self._deadline
            self._deadline = now
        return self._deadline

    def sleep(self) -> None:
        """Wait until the next deadline (at once if it has passed)."""
        delay = self.next_deadline() - time.perf_counter()
        if delay > 0:
            time.sleep(delay)

    def pause(self) -> None:
        """The loop stops ticking for a while (e.g. waiting for input): the next tick starts
        a fresh deadline and its period is not counted."""
        self._deadline = None
        self._tick_start = self._output_at = None

    def summary(self) -> dict:
        """Since the start: ticks, mean rate, share of late periods, longest period; over
        the window: compute- and work-time percentiles (JSON-ready; None where nothing was
        measured)."""
        measured = self.periods > 0
        times = {}
        for name, window in (("compute", self.compute_s), ("work", self.work_s)):
            us = np.array(window) * 1e6
            for label, value in (("p50", 50), ("p99", 99), ("max", None)):
                figure = (us.max() if value is None else np.percentile(us, value)) if len(us) else None
                times[f"{name}_{label}_us"] = None if figure is None else round(float(figure), 1)
        return {
            "ticks": self.ticks,
            "periods": self.periods,
            "late_periods": self.late_periods,
            "rate_hz": round(self.periods / self.period_sum_s, 2) if measured else None,
            "late_period_share": round(self.late_periods / self.periods, 6) if measured else None,
            "period_max_ms": round(self.period_max_s * 1e3, 3) if measured else None,
            **times,
            "dropped_s": round(self.dropped_s, 4),
        }
