"""Per-sensor outlier rejection and filtering, and the fused distance to the step.

Readings follow REP 117: a finite distance (m), -Inf (too close), +Inf (nothing within
max range) or NaN (invalid). :class:`RangeFilter` keeps the last ``window`` readings; its
output is the class (finite / -Inf / +Inf / NaN) that holds the majority of the window,
and for the finite class the median of the finite readings. A median rejects isolated
spikes (up to ``(window-1)//2`` consecutive ones); a reading farther than
``outlier_threshold`` from the current median is counted as an outlier.
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass


def reading_class(d: float) -> int:
    """0 finite, 1 -Inf, 2 +Inf, 3 NaN."""
    if math.isnan(d):
        return 3
    if math.isinf(d):
        return 1 if d < 0 else 2
    return 0


_CLASS_VALUE = {1: -math.inf, 2: math.inf, 3: math.nan}


class RangeFilter:
    """Majority-class median filter over the last ``window`` readings (window 1 = pass-through)."""

    def __init__(self, window: int = 5, outlier_threshold: float = 0.05) -> None:
        if window < 1:
            raise ValueError("window >= 1")
        self.window = window
        self.outlier_threshold = outlier_threshold
        self._buf: deque[float] = deque(maxlen=window)
        self.outliers = 0
        self.value = math.nan

    def reset(self) -> None:
        self._buf.clear()
        self.value = math.nan

    def update(self, d: float) -> float:
        if math.isfinite(self.value) and math.isfinite(d) and abs(d - self.value) > self.outlier_threshold:
            self.outliers += 1
        self._buf.append(d)
        counts = [0, 0, 0, 0]
        for x in self._buf:
            counts[reading_class(x)] += 1
        # ties go to the newest reading's class
        best = max(range(4), key=lambda c: (counts[c], c == reading_class(d)))
        if best == 0:
            self.value = statistics.median(x for x in self._buf if math.isfinite(x))
        else:
            self.value = _CLASS_VALUE[best]
        return self.value


@dataclass(frozen=True)
class SensorReading:
    """One filtered range with its variance (m^2) and the model's range limits (m)."""

    distance: float
    variance: float
    min_range: float
    max_range: float


@dataclass(frozen=True)
class FusedRange:
    distance: float          # m, REP 117 semantics
    variance: float          # m^2 (0 when not finite)
    used: tuple[int, ...]    # indices of the sensors that contributed
    valid: bool              # finite distance


def fuse(readings: Sequence[SensorReading], chi2_gate: float = 9.0) -> FusedRange:
    """Fuse the front sensors (all looking along the same axis) into one distance.

    1. Fold-back guard: when a sensor whose range starts lower sees a finite distance
       below another sensor's min_range, that other sensor's finite reading is dropped
       (a SHARP reads "far" when the target is closer than its peak distance).
    2. Inverse-variance weighted mean of the finite readings, after dropping those
       outside the chi-square gate around the weighted median (3 sigma).
    3. No finite reading: -Inf if the sensor with the lowest min_range says too close, +Inf
       if every non-NaN reading is +Inf, NaN otherwise.
    """
    finite = [(i, r) for i, r in enumerate(readings) if math.isfinite(r.distance)]
    finite = [(i, r) for i, r in finite
              if not any(math.isfinite(o.distance) and o.min_range < r.min_range and o.distance < r.min_range
                         for o in readings)]
    if finite:
        ds = sorted(finite, key=lambda t: t[1].distance)
        med = ds[len(ds) // 2][1].distance
        kept = [(i, r) for i, r in finite
                if (r.distance - med) ** 2 <= chi2_gate * max(r.variance, 1e-8) + 1e-12 or len(finite) == 1]
        if not kept:
            kept = [ds[len(ds) // 2]]
        w = [1.0 / max(r.variance, 1e-8) for _, r in kept]
        d = sum(wi * r.distance for wi, (_, r) in zip(w, kept)) / sum(w)
        return FusedRange(d, 1.0 / sum(w), tuple(i for i, _ in kept), True)
    if readings:
        closest = min(readings, key=lambda r: r.min_range)
        if closest.distance == -math.inf:
            return FusedRange(-math.inf, 0.0, (), False)
        non_nan = [r for r in readings if not math.isnan(r.distance)]
        if non_nan and all(r.distance == math.inf for r in non_nan):
            return FusedRange(math.inf, 0.0, (), False)
    return FusedRange(math.nan, 0.0, (), False)
