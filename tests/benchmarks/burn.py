"""Background CPU load for benchmarks: K processes, each spinning one core.

    with Burners(2) as burn:
        ...                      # the measurement
    print(burn.report().summary())

Each burner is a plain `python -c "while True: pass"` process, in its own session (a
Ctrl-C at the terminal does not reach it) and killed on leaving the block, whatever ends
it (normal exit, exception, KeyboardInterrupt). If the benchmark itself is killed, the
kernel kills the burners (PR_SET_PDEATHSIG). While the block runs, a thread samples the
1-minute load average; the report also says how much CPU the burners really got.

    python tests/benchmarks/burn.py 2    # burn 2 cores until Ctrl-C
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

_PR_SET_PDEATHSIG = 1
_TICK = os.sysconf("SC_CLK_TCK")
SPIN = "while True: pass"


def die_with_parent(parent: int, sig: int = signal.SIGKILL) -> None:
    """In a child, before exec: get ``sig`` when ``parent`` (the benchmark) dies; exit if it already has."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, sig)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:
        os._exit(0)


def cpu_seconds(pid: int) -> float | None:
    """user + system CPU time of a process (s), None if it is gone."""
    try:
        raw = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    f = raw[raw.rindex(")") + 2:].split()
    return (int(f[11]) + int(f[12])) / _TICK


@dataclass
class BurnReport:
    """What a burn saw: its wall time (s), the burners' CPU (core-seconds), load averages."""

    count: int
    wall: float
    burner_cpu: float
    load: list[float] = field(default_factory=list)  # 1-minute load average samples

    @property
    def burner_cores(self) -> float:
        """Mean cores used per burner (1.0: each spun a whole core)."""
        return self.burner_cpu / self.wall / self.count if self.count and self.wall > 0 else 0.0

    @property
    def load_mean(self) -> float:
        return sum(self.load) / len(self.load) if self.load else os.getloadavg()[0]

    @property
    def load_max(self) -> float:
        return max(self.load) if self.load else os.getloadavg()[0]

    def summary(self) -> str:
        burners = (f"{self.count} burner(s) at {self.burner_cores:.2f} core each"
                   if self.count else "no burner")
        return (f"{burners}; load average (1 min) mean {self.load_mean:.2f}, max {self.load_max:.2f} "
                f"over {self.wall:.0f} s on {os.cpu_count()} CPUs")

    def as_dict(self) -> dict[str, float]:
        return {"burners": self.count, "wall_s": self.wall, "burner_cpu_s": self.burner_cpu,
                "burner_cores_each": self.burner_cores, "load_mean": self.load_mean, "load_max": self.load_max}


class Burners:
    """Context manager: ``count`` spinning processes and a load-average sampler."""

    def __init__(self, count: int, sample_period: float = 2.0) -> None:
        if count < 0:
            raise ValueError(f"burner count must be >= 0, got {count}")
        self.count = count
        self.sample_period = sample_period
        self._procs: list[subprocess.Popen[bytes]] = []
        self._cpu: dict[int, float] = {}
        self._load: list[float] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = 0.0
        self._t1: float | None = None

    def __enter__(self) -> Burners:
        self._t0 = time.monotonic()
        parent = os.getpid()
        try:
            for _ in range(self.count):
                self._procs.append(subprocess.Popen(
                    [sys.executable, "-c", SPIN], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL, start_new_session=True,
                    preexec_fn=lambda: die_with_parent(parent)))
        except BaseException:
            self._kill()
            raise
        self._thread = threading.Thread(target=self._sample, name="burn-load", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._stop.set()
        self._kill()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def _sample(self) -> None:
        while True:
            self._load.append(os.getloadavg()[0])
            self._note_cpu()
            if self._stop.wait(self.sample_period):
                return

    def _note_cpu(self) -> None:
        for p in self._procs:
            c = cpu_seconds(p.pid) if p.returncode is None else None
            if c is not None:
                self._cpu[p.pid] = c

    def _kill(self) -> None:
        if self._t1 is None:
            self._t1 = time.monotonic()
        self._note_cpu()
        for p in self._procs:
            if p.poll() is None:
                try:
                    p.kill()
                except ProcessLookupError:
                    pass
        for p in self._procs:
            try:
                p.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                pass

    @property
    def pids(self) -> list[int]:
        return [p.pid for p in self._procs]

    def alive(self) -> int:
        """How many burners are still running."""
        return sum(1 for p in self._procs if p.poll() is None)

    def report(self) -> BurnReport:
        """Figures so far (or of the whole block, once it has ended)."""
        end = self._t1 if self._t1 is not None else time.monotonic()
        if self._t1 is None:
            self._note_cpu()
        return BurnReport(self.count, end - self._t0, sum(self._cpu.values()), list(self._load))


def main() -> int:
    k = int(sys.argv[1]) if len(sys.argv) > 1 else 1
    with Burners(k) as burn:
        print(f"burning {k} core(s), pids {burn.pids}; Ctrl-C to stop", flush=True)
        try:
            threading.Event().wait()
        except KeyboardInterrupt:
            pass
    print(burn.report().summary())
    return 0


if __name__ == "__main__":
    sys.exit(main())
