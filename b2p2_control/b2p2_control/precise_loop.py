"""A fixed-rate loop on its own thread with absolute deadlines, and its timing statistics.

Used by the tension servo (100 Hz actuator commands). rclpy timers run inside the
executor, behind every other callback of the node; this loop instead sleeps on the
monotonic clock until each absolute deadline k·T (optionally a coarse sleep, then a
busy-wait for the last ``spin_s``; none by default: a real-time thread wakes within tens
of microseconds, and the busy-wait holds the GIL and a core), so one late tick does not
shift the following ones. When it falls more than one period behind it skips the missed
deadlines (no burst) and counts them.

Guarantees (tested with a fake clock in tests/core/test_tension_precise_loop.py):
  * every tick starts at or after its deadline, and deadlines are the grid t0 + k·T;
  * every grid deadline is either ticked once or counted in ``stats.overruns``;
  * a tick that ends less than one period behind is followed at once by the next
    deadline's tick (one late tick, then back on the grid: deadlines never shift);
  * a tick that ends more than one period behind skips to the first grid deadline
    after its end, so skipped deadlines never produce a burst of catch-up ticks.

``clock`` and ``sleep`` are injectable (defaults ``time.monotonic`` / ``time.sleep``) so
that this logic is checked deterministically; ``sleep`` must advance ``clock``.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np


class LoopStats:
    """Ring buffer of tick periods and deadline lateness, in seconds."""

    def __init__(self, capacity: int = 6000) -> None:
        self.periods: deque[float] = deque(maxlen=capacity)
        self.lateness: deque[float] = deque(maxlen=capacity)
        self.overruns = 0
        self.ticks = 0
        self.body_max = 0.0        # longest tick body, s
        self.late_events = 0       # ticks started more than 2 ms after their deadline
        self.nominal = 0.0
        self._lock = threading.Lock()

    def record(self, period: float | None, late: float) -> None:
        with self._lock:
            self.ticks += 1
            if late > 0.002:
                self.late_events += 1
            if period is not None:
                self.periods.append(period)
            self.lateness.append(late)

    def summary(self) -> dict[str, float]:
        """p50 / p99 / max of |period − nominal| and of the lateness, s; overruns; ticks."""
        with self._lock:
            per = np.array(self.periods, dtype=float)
            late = np.array(self.lateness, dtype=float)
            out: dict[str, float] = {"ticks": float(self.ticks), "overruns": float(self.overruns),
                                     "late_events": float(self.late_events), "body_max": self.body_max}
        if per.size:
            err = np.abs(per - self.nominal)
            out.update(period_mean=float(per.mean()), period_error_p50=float(np.percentile(err, 50)),
                       period_error_p99=float(np.percentile(err, 99)), period_error_max=float(err.max()))
        if late.size:
            out.update(lateness_p50=float(np.percentile(late, 50)), lateness_p99=float(np.percentile(late, 99)),
                       lateness_max=float(late.max()))
        return out


def try_realtime(priority: int) -> str:
    """Ask for SCHED_FIFO at ``priority`` for the calling thread; returns what happened."""
    if priority <= 0:
        return "SCHED_OTHER (not requested)"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))  # type: ignore[attr-defined]
        return f"SCHED_FIFO {priority}"
    except (AttributeError, PermissionError, OSError) as exc:
        return f"SCHED_OTHER (SCHED_FIFO refused: {exc.__class__.__name__})"


class PreciseLoop:
    """Call ``body(tick_time)`` every ``period`` s on a daemon thread until :meth:`stop`."""

    def __init__(self, period: float, body: Callable[[float], None], spin_s: float = 0.0,
                 realtime_priority: int = 0, name: str = "precise_loop",
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        """``period`` and ``spin_s`` in s; ``clock()`` returns s (monotonic), ``sleep(s)`` blocks."""
        self.period = float(period)
        self.clock = clock
        self.sleep = sleep
        self.body = body
        self.spin_s = spin_s
        self.realtime_priority = realtime_priority
        self.stats = LoopStats()
        self.stats.nominal = self.period
        self.scheduler = "not started"
        self.scheduled = threading.Event()  # set once the loop thread knows its scheduling policy
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.errors = 0
        self.last_error = ""

    def start(self) -> None:
        # The executor thread gives the GIL back sooner with a short switch interval.
        sys.setswitchinterval(min(sys.getswitchinterval(), 0.001))
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def set_period(self, period: float) -> None:
        """Change the period; takes effect from the next deadline."""
        self.period = float(period)
        self.stats.nominal = self.period

    def _run(self) -> None:
        self.scheduler = try_realtime(self.realtime_priority)
        self.scheduled.set()
        self.run()

    def run(self, max_ticks: int | None = None) -> None:
        """The loop itself, in the calling thread, until :meth:`stop` (or ``max_ticks`` ticks).

        :meth:`start` runs it on the loop thread; tests call it directly with a fake clock.
        """
        clock, sleep = self.clock, self.sleep
        next_t = clock() + self.period
        last: float | None = None
        done = 0
        while not self._stop.is_set() and (max_ticks is None or done < max_ticks):
            remaining = next_t - clock()
            if remaining > self.spin_s:
                sleep(remaining - self.spin_s)
            while clock() < next_t:
                pass
            now = clock()
            self.stats.record(None if last is None else now - last, now - next_t)
            last = now
            done += 1
            try:
                self.body(now)
            except Exception as exc:  # noqa: BLE001 - the loop must survive a bad tick
                self.errors += 1
                self.last_error = f"{exc.__class__.__name__}: {exc}"
            self.stats.body_max = max(self.stats.body_max, clock() - now)
            next_t += self.period
            behind = clock() - next_t
            if behind > self.period:
                missed = int(behind // self.period) + 1
                self.stats.overruns += missed
                next_t += missed * self.period
