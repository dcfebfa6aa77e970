"""Start the processes of a system as separate OS processes and stop them cleanly.

Each process runs in its own process group with its output in ``<log_dir>/<name>.log``.
Stopping sends SIGINT to every group (reverse start order), waits, then SIGTERM, SIGABRT
and SIGKILL for what is left, so a Ctrl-C at any moment leaves nothing behind and lets the
recorder close its bag. The processes run with ``PYTHONFAULTHANDLER=1``: a Python process
that crashes (SIGSEGV...) or that is still stuck at SIGABRT writes the stack of every thread
to its log first (written from the C signal handler: it needs no GIL nor a free main
thread, which a process that ignores SIGINT and SIGTERM may not have). How each process
ended is a `ProcessEnd`: a process that ended
from a signal (negative return code), or that the supervisor had to SIGTERM/SIGKILL
because it did not stop on SIGINT, is a failure.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .system import ProcessSpec


def signal_name(signum: int) -> str:
    """``11`` -> ``SIGSEGV``; ``signal 99`` for a number with no name."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


@dataclass(frozen=True)
class ProcessEnd:
    """How one process of the system ended."""

    name: str
    returncode: int | None  # None: still running after SIGKILL (uninterruptible)
    forced: int = 0         # SIGTERM or SIGKILL the supervisor sent after SIGINT was ignored; 0: none

    @property
    def failed(self) -> bool:
        """Ended from a signal, had to be forced, or would not die."""
        return self.returncode is None or self.returncode < 0 or self.forced != 0

    def label(self) -> str:
        """The code as the summary line shows it: ``0``, ``3``, ``-11 (SIGSEGV)``, ``running``."""
        if self.returncode is None:
            return "running"
        if self.returncode < 0:
            return f"{self.returncode} ({signal_name(-self.returncode)})"
        return str(self.returncode)

    def problem(self) -> str:
        """Why this end is a failure ('' if it is not)."""
        if self.forced:
            sent = signal_name(self.forced)
            if self.returncode is None:
                return f"{self.name} did not stop on SIGINT, still running after {sent}"
            if self.returncode == -self.forced:
                return f"{self.name} did not stop on SIGINT, killed ({sent})"
            return f"{self.name} did not stop on SIGINT, killed ({sent}; exit {self.label()})"
        if self.returncode is None:
            return f"{self.name} still running"
        if self.returncode < 0:
            return f"{self.name} died from {signal_name(-self.returncode)} ({self.returncode})"
        return ""


@dataclass
class Running:
    """A started process."""

    spec: ProcessSpec
    popen: subprocess.Popen
    log_path: Path
    started: float
    forced: int = 0  # the last signal beyond SIGINT the supervisor had to send (SIGTERM, SIGKILL)

    def alive(self) -> bool:
        return self.popen.poll() is None

    def log_text(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""


_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the child, before exec: get SIGTERM if the supervisor dies (even by SIGKILL)."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        except (OSError, AttributeError):
            pass


def _child_setup(cpus: Collection[int]) -> Callable[[], None]:
    """What the child does before exec: die with the supervisor, run on ``cpus`` (if any)."""
    def setup() -> None:
        _die_with_parent()
        if cpus:
            os.sched_setaffinity(0, cpus)
    return setup


class Supervisor:
    """Owns the system's processes."""

    def __init__(self, log_dir: Path, env: Mapping[str, str] | None = None,
                 say: Callable[[str], None] = print) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(env if env is not None else os.environ)
        self.env.setdefault("PYTHONFAULTHANDLER", "1")  # stacks in the log on a crash or the SIGABRT of a stuck stop
        self.running: list[Running] = []
        self.say = say

    def start(self, spec: ProcessSpec, argv: Sequence[str], cpus: Collection[int] = ()) -> Running:
        """Start ``argv`` (executable path first) for ``spec``, on ``cpus`` if given (its
        threads inherit them)."""
        log_path = self.log_dir / f"{spec.name}.log"
        with open(log_path, "wb") as out:
            popen = subprocess.Popen(list(argv), env=self.env, stdout=out, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True,
                                     preexec_fn=_child_setup(tuple(cpus)))
        run = Running(spec, popen, log_path, time.monotonic())
        self.running.append(run)
        on = f", CPU {','.join(map(str, sorted(cpus)))}" if cpus else ""
        self.say(f"started {spec.name} (pid {popen.pid}{on}): {' '.join(argv[:1])}")
        return run

    def wait_ready(self, run: Running, timeout: float, interrupted: Callable[[], bool] = lambda: False) -> bool:
        """Wait for the process's ready_log line (if any); False if it died, timed out or
        ``interrupted()`` became true (Ctrl-C during start-up)."""
        if not run.spec.ready_log:
            return run.alive()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not interrupted():
            if run.spec.ready_log in run.log_text():
                return True
            if not run.alive():
                return False
            time.sleep(0.05)  # polling a log file for a condition
        return False

    def dead_required(self) -> list[Running]:
        """Required processes that have exited."""
        return [r for r in self.running if r.spec.required and not r.alive()]

    def stop_all(self, timeout: float = 10.0) -> dict[str, ProcessEnd]:
        """SIGINT every group (reverse order), ``timeout`` s, then SIGTERM (3 s), SIGABRT (1 s:
        the stacks of a stuck Python process) and SIGKILL (3 s) for what is left; returns how
        each process ended, in start order."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGABRT, 1.0),
                          (signal.SIGKILL, 3.0)):
            alive = [r for r in reversed(self.running) if r.alive()]
            if not alive:
                break
            for r in alive:
                if sig != signal.SIGINT:
                    r.forced = int(sig)
                try:
                    os.killpg(r.popen.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            for r in alive:
                try:
                    r.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        # Children a process left in its own group.
        for r in self.running:
            try:
                os.killpg(r.popen.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        return {r.spec.name: ProcessEnd(r.spec.name, r.popen.poll(), r.forced) for r in self.running}
