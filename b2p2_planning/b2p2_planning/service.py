"""ROS-independent helpers of the planner node: request -> configuration, result -> response.

:class:`PlannerPool` keeps the planners of the configurations served. With ``background``
(the node), a configuration not in memory is paved in a worker process: the caller waits up
to ``wait`` s for it, then gets :class:`PavingInProgress` ("retry in N s") while the paving
goes on, so cached configurations are answered meanwhile; the budgets (boxes, seconds,
memory) are applied in the worker, and a paving beyond them is :class:`TooLarge` for every
later request of that configuration. Without ``background`` (command-line tools) it paves
in the caller.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import numpy as np

from b2p2_core.planning.budget import PavingBudget, PavingTooLarge
from b2p2_core.planning.configs import load_robot_configs
from b2p2_core.planning.envelopes import envelope_count
from b2p2_core.planning.model import VgstvConfig
from b2p2_core.planning.paving import cached_pave, store_paving
from b2p2_core.planning.planner import Planner, warm_up
from b2p2_planning.worker import WorkerProcess


class RequestError(ValueError):
    """A malformed request (maps to MALFORMED_REQUEST)."""


class TooLarge(RequestError):
    """A request beyond the node's limits (max_stages, the paving budget): MALFORMED_REQUEST, with a
    message starting "too large:" (PlanPath has no dedicated code)."""

    def __init__(self, message: str) -> None:
        super().__init__(f"too large: {message}")


class PavingInProgress(Exception):
    """The configuration is being paved in the background: retry (maps to PAVING_IN_PROGRESS)."""

    def __init__(self, what: str, elapsed: float, retry: float) -> None:
        super().__init__(f"paving {what}: {elapsed:.1f} s so far; retry in {retry:.0f} s")
        self.retry = retry


def _raise(error: BaseException):
    raise error


def _pave(cfg: VgstvConfig, eps: float, cache_dir: str | None, method: str, budget: PavingBudget,
          write: bool = True):
    """The worker process's job: the paving (from the disk cache when there). ``write=False``:
    a computed paving is left for the caller to store (after it serves it)."""
    return cached_pave(cfg, eps, directory=cache_dir, progress=False, max_boxes=budget.max_boxes, method=method,
                       max_seconds=budget.max_seconds, max_bytes=budget.max_bytes, write=write)


class PlannerPool:
    """Named configurations + an LRU of planners keyed by configuration and precision."""

    def __init__(self, robots_file: str = "", cache_dir: str = "", default_epsilon: float = 1 / 64,
                 min_epsilon: float = 1 / 512, max_planners: int = 8, cluster_size: int = 16,
                 max_paving_boxes: int = 20_000_000, paving_method: str = "sivia", max_stages: int = 3,
                 max_paving_seconds: float = 60.0, max_paving_memory: float = 4 << 30, background: bool = False,
                 on_ready: Callable[[str, float, Planner | None, Exception | None], None] | None = None) -> None:
        if paving_method not in ("sivia", "contractors"):
            raise ValueError(f"paving_method must be 'sivia' or 'contractors', got {paving_method!r}")
        self.named = load_robot_configs(robots_file or None)
        self.cache_dir = cache_dir or None
        self.paving_method = paving_method
        self.budget = PavingBudget(max_boxes=max_paving_boxes, max_seconds=max_paving_seconds,
                                   max_bytes=max_paving_memory)
        self.default_epsilon, self.min_epsilon = default_epsilon, min_epsilon
        self.max_planners, self.cluster_size, self.max_stages = max_planners, cluster_size, max_stages
        self._planners: OrderedDict[tuple[str, float], Planner] = OrderedDict()
        self.background = background
        # (name, eps, planner or None, error or None) when a background paving ends; planner and
        # error both set: served, but its cache file could not be written
        self.on_ready = on_ready
        self._lock = threading.Lock()
        self._jobs: dict[tuple[str, float], tuple[Any, float, VgstvConfig]] = {}  # AsyncResult, start, config
        self._failed: dict[tuple[str, float], Exception] = {}
        self._workers: WorkerProcess | None = None
        if background:  # one worker process, started now (its imports and compiled loops take a second)
            self._workers = WorkerProcess(initializer=functools.partial(warm_up, queries=False))
            threading.Thread(target=warm_up, name="planner-warm-up", daemon=True).start()

    def resolve(self, robot: Any, epsilon: float) -> tuple[VgstvConfig, float]:
        """Configuration and precision of a request (b2p2_msgs/RobotConfiguration + epsilon)."""
        if not math.isfinite(epsilon) or epsilon < 0:
            raise RequestError(f"epsilon must be >= 0 (0 = default), got {epsilon}")
        name = str(robot.name)
        if name:
            if name not in self.named:
                raise RequestError(f"unknown robot configuration {name!r} (known: {', '.join(sorted(self.named))})")
            cfg, eps = self.named[name]
        else:
            n = int(robot.stages)
            lower, upper = list(robot.lower), list(robot.upper)
            if n < 1:
                raise RequestError("robot.stages must be >= 1")
            if n > self.max_stages:
                raise TooLarge(f"robot.stages = {n} exceeds max_stages = {self.max_stages} (the {n + 2} wheels "
                               f"have {envelope_count(n + 2) if n < 40 else 'astronomically many'} envelopes; "
                               "the paving grows factorially with them)")
            if len(lower) != 2 * n or len(upper) != 2 * n:
                raise RequestError(f"robot.lower/upper need 2 x stages = {2 * n} values "
                                   f"(got {len(lower)} and {len(upper)})")
            vals = [robot.base_length, robot.track_min, robot.track_max, *lower, *upper]
            if not all(math.isfinite(float(v)) for v in vals):
                raise RequestError("robot configuration contains NaN or infinity")
            try:
                cfg = VgstvConfig(n, float(robot.base_length), tuple(float(v) for v in lower),
                                  tuple(float(v) for v in upper), float(robot.track_min), float(robot.track_max))
            except ValueError as exc:  # inverted bounds, negative lengths, ...
                raise RequestError(str(exc)) from None
            eps = self.default_epsilon
        if epsilon > 0:
            eps = float(epsilon)
        if not self.min_epsilon <= eps <= 0.5:
            raise RequestError(f"epsilon {eps} outside [{self.min_epsilon}, 0.5]")
        return cfg, eps

    def planner(self, cfg: VgstvConfig, eps: float, wait: float = 0.0) -> tuple[Planner, bool]:
        """(planner, built_now); :class:`TooLarge` when the paving exceeds its budget. In the
        background, :class:`PavingInProgress` if the paving takes longer than ``wait`` s."""
        key = (cfg.key(), eps)
        with self._lock:
            if key in self._planners:
                self._planners.move_to_end(key)
                return self._planners[key], False
            if key in self._failed:
                raise self._failed[key]
        if not self.background:
            return self._install(key, cfg, self._paving(cfg, eps)), True
        job = self.prepare(cfg, eps)
        job.wait(max(0.0, wait))
        if job.ready():  # its callback has run: the planner is installed or the failure kept
            with self._lock:
                if key in self._planners:
                    return self._planners[key], True
                raise self._failed[key]
        _, started, _ = self._jobs.get(key, (None, time.monotonic(), cfg))
        raise PavingInProgress(cfg.name or "the inline robot", time.monotonic() - started, 1.0)

    def prepare(self, cfg: VgstvConfig, eps: float):
        """Start paving ``cfg`` in the background unless it is paved or being paved; returns the job."""
        key = (cfg.key(), eps)
        with self._lock:
            if key in self._jobs:
                return self._jobs[key][0]
            args = (cfg, eps, self.cache_dir, self.paving_method, self.budget, False)
            job = self._workers.submit(_pave, args, callback=lambda paving: self._collect(key, paving),
                                       error_callback=lambda exc: self._collect(key, error=exc))
            self._jobs[key] = (job, time.monotonic(), cfg)
            return job

    def pending(self) -> int:
        """Pavings running or queued in the background."""
        with self._lock:
            return len(self._jobs)

    def _collect(self, key: tuple[str, float], paving: Any = None, error: BaseException | None = None) -> None:
        """A background job ended (the worker's callback, before the job reads as ready):
        install its planner, or remember its failure for the requests of that configuration."""
        with self._lock:
            entry = self._jobs.get(key)
        if entry is None:
            return
        cfg = entry[2]
        planner: Planner | None = None
        failure: Exception | None = None
        try:
            if error is not None:
                self._checked(lambda: _raise(error))
            planner = self._install(key, cfg, paving)
        except Exception as exc:  # noqa: BLE001 - kept for the requests of that configuration
            failure = exc
            with self._lock:
                self._failed[key] = exc
        with self._lock:
            del self._jobs[key]
        if self.on_ready is not None:
            try:
                self.on_ready(cfg.name or "inline robot", key[1], planner, failure)
            except Exception:  # noqa: BLE001 - a failing report must not stop the worker's reader thread
                pass
        if planner is not None and "cache_path" in paving.stats:  # served first, then stored
            try:
                store_paving(paving, paving.stats.pop("cache_path"))
            except OSError as exc:
                if self.on_ready is not None:
                    self.on_ready(cfg.name or "inline robot", key[1], planner, exc)

    @staticmethod
    def _checked(get: Callable[[], Any]):
        try:
            return get()
        except PavingTooLarge as exc:
            raise TooLarge(f"{exc} (limits: max_paving_boxes, max_paving_seconds, max_paving_memory_mb)") from None

    def _paving(self, cfg: VgstvConfig, eps: float):
        return self._checked(lambda: _pave(cfg, eps, self.cache_dir, self.paving_method, self.budget))

    def _install(self, key: tuple[str, float], cfg: VgstvConfig, paving) -> Planner:
        pl = Planner(paving, self.cluster_size)
        pl.config = cfg  # keep names / offsets of this configuration
        with self._lock:
            self._planners[key] = pl
            while len(self._planners) > self.max_planners:
                self._planners.popitem(last=False)
        return pl

    def close(self) -> None:
        """Stop the background worker at once (a paving in progress is abandoned)."""
        if self._workers is not None:
            self._workers.close()
            self._workers = None


def joint_vector(values: Any, cfg: VgstvConfig, what: str) -> np.ndarray:
    v = np.asarray(list(values), dtype=float)
    if v.size != cfg.dim:
        raise RequestError(f"{what} needs {cfg.dim} joint values, got {v.size}")
    if not np.all(np.isfinite(v)):
        raise RequestError(f"{what} contains NaN or infinity")
    return cfg.from_joint(v)
