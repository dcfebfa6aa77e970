"""The n-stage VGSTV of thesis chapter 4 (4.13, 4.23).

q = [B, q1, q2, ..., q2n]: B (the distance wheel 1 - wheel 2) is a fixed parameter of the
configuration; the planner's variables are q1..q2n (0-based array index j = q_{j+1}):
odd entries q1, q3, ... are revolute angles (rad), even entries q2, q4, ... prismatic lengths
(in the unit of B). Wheel 1 is at (0, 0), wheel 2 at (B, 0), and wheel k+2 = wheel k+1 +
q_{2k} (cos Φ_k, sin Φ_k) with Φ_k = q1 + q3 + ... + q_{2k-1} (4.23). The plane is the
robot's sagittal plane (for B2P2: the chassis x-z plane, x forward, z up).

Links: link 0 is B (absolute angle 0), link k = 1..n has length q_{2k} and absolute angle
Φ_k. The constraint (4.14) is L_min <= L <= L_max on L, the perimeter of the convex hull of
the wheel centres (the constant 2 π R of the wheel radius is dropped).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

TWO_PI = 2.0 * math.pi


def _frozen(a: NDArray) -> NDArray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class VgstvConfig:
    """One robot configuration: geometry, joint domain and track band."""

    stages: int
    base_length: float
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    track_min: float
    track_max: float
    name: str = ""
    joint_names: tuple[str, ...] = ()
    joint_offsets: tuple[float, ...] = ()  # q = joint value + offset (e.g. B2P2: q2 = l + L2)
    joint_velocities: tuple[float, ...] = ()  # per joint, /s, for trajectory timing
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        n = self.stages
        if n < 1:
            raise ValueError("stages must be >= 1")
        if len(self.lower) != 2 * n or len(self.upper) != 2 * n:
            raise ValueError(f"lower and upper need 2n = {2 * n} values")
        vals = [self.base_length, self.track_min, self.track_max, *self.lower, *self.upper]
        if not all(math.isfinite(v) for v in vals):
            raise ValueError("configuration values must be finite")
        if not self.base_length > 0:
            raise ValueError("base_length must be > 0")
        for j, (lo, hi) in enumerate(zip(self.lower, self.upper)):
            if not lo < hi:
                raise ValueError(f"bound {j + 1}: lower {lo} must be below upper {hi}")
            if j % 2 == 1 and lo < 0:
                raise ValueError(f"q{j + 1} is a length: its lower bound must be >= 0")
            if j % 2 == 0 and hi - lo > TWO_PI:
                raise ValueError(f"q{j + 1} is an angle: its domain must not exceed 2π")
        if not 0 <= self.track_min < self.track_max:
            raise ValueError("need 0 <= track_min < track_max")
        for attr in ("joint_names", "joint_offsets", "joint_velocities"):
            v = getattr(self, attr)
            if v and len(v) != 2 * n:
                raise ValueError(f"{attr} needs 2n = {2 * n} values")

    @property
    def dim(self) -> int:
        return 2 * self.stages

    @property
    def n_wheels(self) -> int:
        return self.stages + 2

    def __getstate__(self) -> dict[str, Any]:
        """The fields only: the cached arrays below are rebuilt (read-only) after unpickling."""
        return {f: self.__dict__[f] for f in self.__dataclass_fields__}

    # the arrays below are computed once (the configuration is frozen) and read-only

    @cached_property
    def lo(self) -> NDArray[np.float64]:
        return _frozen(np.array(self.lower, dtype=float))

    @cached_property
    def hi(self) -> NDArray[np.float64]:
        return _frozen(np.array(self.upper, dtype=float))

    @cached_property
    def periodic(self) -> NDArray[np.bool_]:
        """Angle dimensions whose domain is a full turn (hi - lo == 2π in float): wrap-around."""
        out = np.zeros(self.dim, dtype=bool)
        for j in range(0, self.dim, 2):
            out[j] = (self.upper[j] - self.lower[j]) == TWO_PI or math.isclose(
                self.upper[j] - self.lower[j], TWO_PI, rel_tol=0, abs_tol=1e-12)
        return _frozen(out)

    @property
    def names(self) -> tuple[str, ...]:
        return self.joint_names or tuple(f"q{j + 1}" for j in range(self.dim))

    @cached_property
    def offsets(self) -> NDArray[np.float64]:
        return _frozen(np.array(self.joint_offsets or (0.0,) * self.dim, dtype=float))

    def key(self) -> str:
        """Stable hash of everything that changes the paving (not names/timing)."""
        return self._key

    @cached_property
    def _key(self) -> str:
        payload = json.dumps({"n": self.stages, "B": repr(float(self.base_length)),
                              "lo": [repr(float(v)) for v in self.lower],
                              "hi": [repr(float(v)) for v in self.upper],
                              "L": [repr(float(self.track_min)), repr(float(self.track_max))]},
                             sort_keys=True)
        return hashlib.sha256(payload.encode()).hexdigest()[:16]

    def to_joint(self, q: ArrayLike) -> NDArray[np.float64]:
        """Model coordinates q -> joint values (subtract the offsets)."""
        return np.asarray(q, dtype=float) - self.offsets

    def from_joint(self, v: ArrayLike) -> NDArray[np.float64]:
        """Joint values -> model coordinates q."""
        return np.asarray(v, dtype=float) + self.offsets


def link_lengths_angles(cfg: VgstvConfig, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Link lengths and absolute angles of a point q (shape (..., 2n)) -> (..., n+1) each."""
    q = np.asarray(q, dtype=float)
    lengths = np.concatenate([np.full(q.shape[:-1] + (1,), cfg.base_length), q[..., 1::2]], axis=-1)
    angles = np.concatenate([np.zeros(q.shape[:-1] + (1,)), np.cumsum(q[..., 0::2], axis=-1)], axis=-1)
    return lengths, angles


def wheel_positions(cfg: VgstvConfig, q: ArrayLike) -> NDArray[np.float64]:
    """Wheel centres (4.23) of a point q: shape (..., n+2, 2)."""
    lengths, angles = link_lengths_angles(cfg, q)
    steps = np.stack([lengths * np.cos(angles), lengths * np.sin(angles)], axis=-1)
    zero = np.zeros(steps.shape[:-2] + (1, 2))
    return np.concatenate([zero, np.cumsum(steps, axis=-2)], axis=-2)


def hull_order_of(points: Sequence[tuple[Any, Any]]) -> list[int]:
    """Indices of the strict convex hull, counter-clockwise from the lowest index (monotone chain).

    Generic over the number type: floats here, mpmath numbers in the exact checker.
    """
    pts = sorted((x, y, i) for i, (x, y) in enumerate(points))

    def cross(o: Any, a: Any, b: Any) -> Any:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = [p[2] for p in lower[:-1] + upper[:-1]]
    k = hull.index(min(hull))
    return hull[k:] + hull[:k]


def convex_hull_order(points: NDArray[np.float64]) -> list[int]:
    """Indices of the strict convex hull of float points (see :func:`hull_order_of`)."""
    return hull_order_of([(float(x), float(y)) for x, y in points])


def hull_perimeter(cfg: VgstvConfig, q: ArrayLike) -> float:
    """Perimeter of the convex hull of the wheel centres at a point q (float reference)."""
    w = wheel_positions(cfg, q)
    order = convex_hull_order(w)
    return float(sum(np.hypot(*(w[order[(i + 1) % len(order)]] - w[order[i]])) for i in range(len(order))))
