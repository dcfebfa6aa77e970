"""One worker process that runs jobs one at a time, and stops at once whatever it is doing.

:class:`WorkerProcess` replaces a one-process ``multiprocessing.Pool``, whose ``terminate()``
can hang for ever: it takes the lock of the task queue, which an idle worker holds while it
waits for a task (seen on the planner: SIGTERM some seconds after a paving, the node never
exited). Here the parent and the worker share a pipe and nothing else: :meth:`close` ends the
worker (SIGTERM, SIGKILL after a grace period) and fails the jobs it had not finished.

The worker is spawned (not forked: the node has DDS threads) when the object is created, so
its imports overlap the node's start-up. Ctrl-C reaches the whole process group: the worker
ignores SIGINT and leaves its end to the node.
"""

from __future__ import annotations

import multiprocessing
import signal
import threading
from collections import deque
from collections.abc import Callable
from typing import Any


def _serve(conn, initializer: Callable[[], None] | None) -> None:
    """The worker's loop: (function, args) in, (ok, result or exception) out; None ends it.
    ``initializer`` runs first (its failure only costs the time it would have saved)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if initializer is not None:
        try:
            initializer()
        except Exception:  # noqa: BLE001 - a warm-up, not a job
            pass
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        fn, args = job
        try:
            reply = (True, fn(*args))
        except BaseException as exc:  # noqa: BLE001 - every failure goes back to the caller
            reply = (False, exc)
        try:
            conn.send(reply)
        except (BrokenPipeError, OSError):
            return


class WorkerClosed(RuntimeError):
    """The job was abandoned: :meth:`WorkerProcess.close` stopped the worker before it ended."""


class Job:
    """A submitted job: :meth:`ready` once its callback has run."""

    def __init__(self, callback: Callable[[Any], None], error_callback: Callable[[BaseException], None]) -> None:
        self._callback, self._error_callback = callback, error_callback
        self._done = threading.Event()

    def ready(self) -> bool:
        return self._done.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        return self._done.wait(timeout)

    def _finish(self, ok: bool, value: Any) -> None:
        try:
            (self._callback if ok else self._error_callback)(value)
        finally:
            self._done.set()


class WorkerProcess:
    """A spawned process running submitted ``fn(*args)`` one at a time, in order; results come
    back to callbacks run on a reader thread of this process."""

    def __init__(self, grace: float = 2.0, initializer: Callable[[], None] | None = None) -> None:
        """``initializer``: a module-level function the worker runs once before its first job
        (imports, caches)."""
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, initializer), name="b2p2-paving-worker", daemon=True)
        self._proc.start()
        child.close()
        self.grace = grace
        self._lock = threading.Lock()
        self._jobs: deque[Job] = deque()  # submitted, not finished: the worker answers in order
        self._closed = False
        self._reader = threading.Thread(target=self._read, name="paving-results", daemon=True)
        self._reader.start()

    def submit(self, fn: Callable[..., Any], args: tuple, callback: Callable[[Any], None],
               error_callback: Callable[[BaseException], None]) -> Job:
        """Queue ``fn(*args)`` (both picklable: a module-level function)."""
        job = Job(callback, error_callback)
        with self._lock:
            if self._closed:
                raise RuntimeError("the worker process is closed")
            self._jobs.append(job)
            self._conn.send((fn, args))
        return job

    def _read(self) -> None:
        while True:
            try:
                ok, value = self._conn.recv()
            except (EOFError, OSError):
                break
            with self._lock:
                job = self._jobs.popleft()
            job._finish(ok, value)
        with self._lock:
            left, self._jobs = list(self._jobs), deque()
            closed = self._closed
        for job in left:
            job._finish(False, WorkerClosed("abandoned: the worker was stopped") if closed else
                        RuntimeError("the worker process ended before the job"))

    def close(self) -> None:
        """End the worker now (a job in progress is abandoned and fails with :class:`WorkerClosed`);
        never blocks longer than the grace period and a kill."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(self.grace)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join()
        self._reader.join(self.grace)  # the worker's end is closed: the reader sees the end of the pipe
        self._conn.close()
