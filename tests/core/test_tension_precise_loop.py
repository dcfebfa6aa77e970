"""The servo's fixed-rate loop (b2p2_control.precise_loop): deadlines, skips, no burst, statistics.

The scheduling logic is checked deterministically with a fake clock (``clock=`` / ``sleep=``
injected), so these tests do not depend on the machine's speed or load. Real-time figures
(period error, lateness on this machine) are measured by tests/benchmarks/bench_tension_loop.py.
"""

from __future__ import annotations

import random

import pytest
from ros_harness import wait_for

pl = pytest.importorskip("b2p2_control.precise_loop")

T = 0.01  # s


class FakeClock:
    """Monotonic time that moves only when slept on, when a tick body 'works', and by
    ``read_step`` s per read (time passes when you look: the loop's final spin terminates)."""

    def __init__(self, t0: float = 1000.0, read_step: float = 1e-9) -> None:
        self.t = t0
        self.read_step = read_step
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        self.t += self.read_step
        return self.t

    def sleep(self, d: float) -> None:
        assert d >= 0.0, f"negative sleep {d}"
        self.sleeps.append(d)
        self.t += d

    def work(self, d: float) -> None:
        self.t += d


def run_fake(n: int, bodies: dict[int, float] | None = None, spin_s: float = 0.0,
             period: float = T, on_tick=None, read_step: float = 1e-9):
    """Run ``n`` ticks; tick i's body lasts ``bodies[i]`` s. Returns (loop, clock, t0, tick times)."""
    clock = FakeClock(read_step=read_step)
    t0 = clock.t
    ticks: list[float] = []
    bodies = bodies or {}

    def body(now: float) -> None:
        ticks.append(now)
        i = len(ticks) - 1
        if on_tick is not None:
            on_tick(i, loop)
        clock.work(bodies.get(i, 0.0))

    loop = pl.PreciseLoop(period, body, spin_s=spin_s, clock=clock, sleep=clock.sleep)
    loop.run(max_ticks=n)
    return loop, clock, t0, ticks


def deadline_indices(loop, t0: float, ticks: list[float], period: float = T) -> list[int]:
    """Grid index k of each tick's deadline t0 + k·T (deadline = start − lateness)."""
    out = []
    for now, late in zip(ticks, loop.stats.lateness):
        k = (now - late - t0) / period
        assert k == pytest.approx(round(k), abs=1e-4), "deadline off the grid"
        out.append(round(k))
    return out


@pytest.mark.parametrize("spin_s, read_step", [(0.0, 1e-9), (0.0003, 1e-6)])
def test_steady_ticks_sit_on_the_absolute_grid(spin_s, read_step):
    tol = 20 * read_step + 1e-7
    loop, clock, t0, ticks = run_fake(50, spin_s=spin_s, read_step=read_step)
    assert len(ticks) == 50 and loop.stats.ticks == 50
    for k, t in enumerate(ticks, start=1):
        assert t == pytest.approx(t0 + k * T, abs=tol)  # absolute deadlines: no drift over 50 ticks
    s = loop.stats.summary()
    assert s["overruns"] == 0 and s["late_events"] == 0
    assert s["period_error_max"] < tol and s["lateness_max"] < tol
    # one coarse sleep to spin_s before each deadline, then the short spin
    assert len(clock.sleeps) == 50
    assert all(d == pytest.approx(T - spin_s, abs=tol) for d in clock.sleeps[1:])


def test_late_tick_is_followed_at_once_by_the_next_deadline_without_shifting_the_grid():
    # tick 10 (deadline t0 + 11 T) works 1.5 T: it ends 0.5 T after deadline 12.
    loop, _, t0, ticks = run_fake(20, {10: 1.5 * T})
    ks = deadline_indices(loop, t0, ticks)
    assert ks == list(range(1, 21))  # no deadline skipped, none shifted
    assert ticks[11] == pytest.approx(t0 + 12.5 * T, abs=1e-6)  # at once: 0.5 T late
    assert ticks[12] == pytest.approx(t0 + 13 * T, abs=1e-6)    # back on the grid
    assert loop.stats.overruns == 0 and loop.stats.late_events == 1


def test_overrun_skips_missed_deadlines_without_a_burst():
    # tick 10 (deadline 11) works 3.5 T: ends at 14.5 T; deadlines 12, 13, 14 are skipped.
    loop, _, t0, ticks = run_fake(20, {10: 3.5 * T})
    ks = deadline_indices(loop, t0, ticks)
    assert ks[:11] == list(range(1, 12))
    assert ks[11:] == list(range(15, 24))
    assert loop.stats.overruns == 3
    assert ticks[11] == pytest.approx(t0 + 15 * T, abs=1e-6)  # first grid deadline after the end
    periods = [b - a for a, b in zip(ticks, ticks[1:])]
    assert min(periods) == pytest.approx(T, abs=1e-6)  # no catch-up burst after the slow tick
    assert loop.stats.body_max == pytest.approx(3.5 * T, abs=1e-6)
    assert loop.stats.summary()["lateness_max"] < 1e-6  # skipped, so the next tick is on time


@pytest.mark.parametrize("seed", range(5))
def test_random_tick_bodies_every_deadline_ticked_once_or_counted(seed):
    rng = random.Random(seed)
    bodies = {i: rng.choice([0.0, 0.2 * T, 0.9 * T, 1.0 * T, 1.3 * T, 2.0 * T, 4.7 * T]) for i in range(300)}
    bodies[299] = 0.0  # no deadline skipped after the last tick (they would have no successor to check)
    loop, _, t0, ticks = run_fake(300, bodies)
    ks = deadline_indices(loop, t0, ticks)
    assert all(b > a for a, b in zip(ks, ks[1:]))           # each deadline at most once, in order
    assert len(ks) + loop.stats.overruns == ks[-1]         # the others are counted as skipped
    assert all(late >= 0.0 for late in loop.stats.lateness)  # never early
    for i in range(1, len(ticks)):
        assert ticks[i] >= ticks[i - 1] + bodies[i - 1] - 1e-6  # ticks never overlap
        # late only because the previous body overflowed its deadline, never by more than one period
        assert loop.stats.lateness[i] <= T + 1e-6
    # no burst: at most two tick starts in any window of one period
    for i in range(len(ticks) - 2):
        assert ticks[i + 2] - ticks[i] >= T - 1e-6


def test_exceptions_are_counted_and_the_period_change_takes_effect_at_the_next_deadline():
    def on_tick(i, loop):
        if i == 3:
            raise RuntimeError("bad tick")
        if i == 9:
            loop.set_period(2 * T)

    loop, _, t0, ticks = run_fake(15, on_tick=on_tick)
    assert loop.errors == 1 and "bad tick" in loop.last_error and len(ticks) == 15
    periods = [b - a for a, b in zip(ticks, ticks[1:])]
    assert all(p == pytest.approx(T, abs=1e-6) for p in periods[:9])
    assert all(p == pytest.approx(2 * T, abs=1e-6) for p in periods[9:])
    assert loop.stats.nominal == 2 * T


def test_stop_from_the_body_ends_the_loop():
    def on_tick(i, loop):
        if i == 4:
            loop.stop()

    loop, _, _, ticks = run_fake(100, on_tick=on_tick)
    assert len(ticks) == 5


def test_thread_runs_the_body_and_stops():
    """The real thread and clock: no timing figure asserted, only that it ticks and stops."""
    ticks: list[float] = []
    loop = pl.PreciseLoop(T, ticks.append, name="test_loop")
    loop.start()
    try:
        wait_for(lambda: len(ticks) >= 10, 10.0, what="10 ticks of the real loop")
    finally:
        loop.stop()
    assert not loop._thread.is_alive()
    assert loop.scheduler.startswith("SCHED_OTHER")
    assert all(b > a for a, b in zip(ticks, ticks[1:]))


def test_realtime_request_reports_what_happened():
    assert pl.try_realtime(0).startswith("SCHED_OTHER")
