"""The planner's paving worker (b2p2_planning.worker): a real spawned process. Results and
errors come back to their callbacks in order; close() ends it at once, idle or busy, and a
worker that dies fails its jobs instead of leaving them waiting."""

from __future__ import annotations

import math
import operator
import os
import signal
import threading
import time

import pytest

pytest.importorskip("b2p2_planning")

from b2p2_planning.worker import WorkerClosed, WorkerProcess  # noqa: E402


class Outcomes:
    """What the callbacks received, in arrival order."""

    def __init__(self) -> None:
        self.items: list[tuple[str, object]] = []
        self.lock = threading.Lock()

    def ok(self, tag: str):
        return lambda value: self._add(tag, value)

    def error(self, tag: str):
        return lambda exc: self._add(tag, exc)

    def _add(self, tag: str, value: object) -> None:
        with self.lock:
            self.items.append((tag, value))


def test_results_and_errors_come_back_in_order_and_an_idle_worker_closes_at_once():
    worker = WorkerProcess()
    got = Outcomes()
    try:
        slow = worker.submit(time.sleep, (0.2,), got.ok("slow"), got.error("slow"))
        add = worker.submit(operator.add, (2, 3), got.ok("add"), got.error("add"))
        bad = worker.submit(math.sqrt, (-1.0,), got.ok("bad"), got.error("bad"))
        assert bad.wait(60.0) and slow.ready() and add.ready()
        assert [t for t, _ in got.items] == ["slow", "add", "bad"]
        assert got.items[1][1] == 5
        assert isinstance(got.items[2][1], ValueError)
    finally:
        t0 = time.monotonic()
        worker.close()
        assert time.monotonic() - t0 < worker.grace + 1.0


def test_close_abandons_a_job_in_progress_and_fails_it():
    worker = WorkerProcess()
    got = Outcomes()
    long = worker.submit(time.sleep, (600.0,), got.ok("long"), got.error("long"))
    queued = worker.submit(operator.add, (1, 1), got.ok("queued"), got.error("queued"))
    t0 = time.monotonic()
    worker.close()
    assert time.monotonic() - t0 < worker.grace + 1.0
    assert long.wait(5.0) and queued.wait(5.0)
    assert [t for t, _ in got.items] == ["long", "queued"]
    assert all(isinstance(v, WorkerClosed) for _, v in got.items)
    with pytest.raises(RuntimeError, match="closed"):
        worker.submit(operator.add, (1, 1), got.ok("late"), got.error("late"))


def test_a_killed_worker_fails_its_jobs():
    worker = WorkerProcess()
    got = Outcomes()
    try:
        job = worker.submit(time.sleep, (600.0,), got.ok("long"), got.error("long"))
        os.kill(worker._proc.pid, signal.SIGKILL)
        assert job.wait(30.0)
        assert len(got.items) == 1 and isinstance(got.items[0][1], RuntimeError)
        assert not isinstance(got.items[0][1], WorkerClosed) and "ended" in str(got.items[0][1])
    finally:
        worker.close()
