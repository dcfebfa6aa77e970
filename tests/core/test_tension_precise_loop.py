"""The servo's fixed-rate loop thread (b2p2_control.precise_loop): rate, statistics, overruns."""

from __future__ import annotations

import threading
import time

import pytest

pl = pytest.importorskip("b2p2_control.precise_loop")


def test_loop_runs_at_its_rate_and_counts_overruns():
    ticks: list[float] = []
    slow = threading.Event()
    done = threading.Event()

    def body(now: float) -> None:
        ticks.append(now)
        if slow.is_set():
            slow.clear()
            time.sleep(0.035)  # one tick 3.5 periods long: deadlines are skipped, not burst
        if len(ticks) >= 60:
            done.set()

    loop = pl.PreciseLoop(0.01, body)
    loop.start()
    try:
        while len(ticks) < 30:
            time.sleep(0.01)
        slow.set()
        assert done.wait(5.0)
    finally:
        loop.stop()
    s = loop.stats.summary()
    assert s["ticks"] >= 60 and s["overruns"] >= 2
    periods = sorted(b - a for a, b in zip(ticks, ticks[1:]))
    # Loose bounds: this checks the loop's logic (deadlines skipped, not burst), not the
    # machine's timing, which the benchmark measures. A catch-up burst would give ~0 s.
    assert periods[len(periods) // 2] == pytest.approx(0.01, abs=0.004)
    assert min(periods) > 0.001  # no burst after the slow tick
    assert s["body_max"] >= 0.03 and "period_error_p99" in s


def test_loop_survives_exceptions_and_period_change():
    n = [0]

    def body(now: float) -> None:
        n[0] += 1
        if n[0] == 3:
            raise RuntimeError("bad tick")

    loop = pl.PreciseLoop(0.01, body)
    loop.start()
    try:
        deadline = time.monotonic() + 5.0
        while n[0] < 10 and time.monotonic() < deadline:
            time.sleep(0.01)
        loop.set_period(0.02)
        assert loop.stats.nominal == 0.02
    finally:
        loop.stop()
    assert loop.errors == 1 and "bad tick" in loop.last_error and n[0] >= 10


def test_realtime_request_reports_what_happened():
    assert pl.try_realtime(0).startswith("SCHED_OTHER")
