"""ROS-independent helpers of the planner node: request -> configuration, result -> response."""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any

import numpy as np

from b2p2_core.planning.budget import PavingTooLarge
from b2p2_core.planning.configs import load_robot_configs
from b2p2_core.planning.envelopes import envelope_count
from b2p2_core.planning.model import VgstvConfig
from b2p2_core.planning.paving import cached_pave
from b2p2_core.planning.planner import Planner


class RequestError(ValueError):
    """A malformed request (maps to MALFORMED_REQUEST)."""


class TooLarge(RequestError):
    """A request beyond the node's limits (max_stages, the paving budget): MALFORMED_REQUEST, with a
    message starting "too large:" (PlanPath has no dedicated code)."""

    def __init__(self, message: str) -> None:
        super().__init__(f"too large: {message}")


class PlannerPool:
    """Named configurations + an LRU of planners keyed by configuration and precision."""

    def __init__(self, robots_file: str = "", cache_dir: str = "", default_epsilon: float = 1 / 64,
                 min_epsilon: float = 1 / 512, max_planners: int = 8, cluster_size: int = 16,
                 max_paving_boxes: int = 20_000_000, paving_method: str = "sivia", max_stages: int = 3,
                 max_paving_seconds: float = 60.0, max_paving_memory: float = 4 << 30) -> None:
        if paving_method not in ("sivia", "contractors"):
            raise ValueError(f"paving_method must be 'sivia' or 'contractors', got {paving_method!r}")
        self.paving_method = paving_method
        self.named = load_robot_configs(robots_file or None)
        self.cache_dir = cache_dir or None
        self.default_epsilon = default_epsilon
        self.min_epsilon = min_epsilon
        self.max_planners = max_planners
        self.cluster_size = cluster_size
        self.max_paving_boxes = max_paving_boxes
        self.max_stages = max_stages
        self.max_paving_seconds = max_paving_seconds
        self.max_paving_memory = max_paving_memory
        self._planners: OrderedDict[tuple[str, float], Planner] = OrderedDict()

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

    def planner(self, cfg: VgstvConfig, eps: float) -> tuple[Planner, bool]:
        """(planner, built_now); :class:`TooLarge` when the paving exceeds its budget."""
        key = (cfg.key(), eps)
        if key in self._planners:
            self._planners.move_to_end(key)
            return self._planners[key], False
        try:
            paving = cached_pave(cfg, eps, directory=self.cache_dir, progress=False, max_boxes=self.max_paving_boxes,
                                 method=self.paving_method, max_seconds=self.max_paving_seconds,
                                 max_bytes=self.max_paving_memory)
        except PavingTooLarge as exc:
            raise TooLarge(f"{exc} (limits: max_paving_boxes, max_paving_seconds, max_paving_memory_mb)") from None
        pl = Planner(paving, self.cluster_size)
        pl.config = cfg  # keep names / offsets of this configuration
        self._planners[key] = pl
        while len(self._planners) > self.max_planners:
            self._planners.popitem(last=False)
        return pl, True


def joint_vector(values: Any, cfg: VgstvConfig, what: str) -> np.ndarray:
    v = np.asarray(list(values), dtype=float)
    if v.size != cfg.dim:
        raise RequestError(f"{what} needs {cfg.dim} joint values, got {v.size}")
    if not np.all(np.isfinite(v)):
        raise RequestError(f"{what} contains NaN or infinity")
    return cfg.from_joint(v)
