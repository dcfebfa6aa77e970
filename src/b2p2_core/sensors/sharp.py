"""SHARP infrared range finders: output voltage <-> distance (SI: m, V).

Each model is its datasheet's typical output curve ("Analog output voltage vs distance
to reflective object", white paper 90 % reflectance), digitised as (distance, voltage)
points. The first point is the peak of the curve; the valid range is
[min_range, max_range]. Between two points the curve is interpolated linearly in the
inverse distance 1/d (the datasheets' second figure shows the output is close to linear
in 1/d). Beyond the last point it is extrapolated in 1/d (clamped at 0 V); below the peak
the output folds back (falls linearly towards ``foldback_at_zero`` x peak at 0 m): the
real sensors' ambiguity, which the simulator reproduces and the fusion guards against.

The curves are approximate digitisations: YAML overrides (``SharpCurve.from_dict``)
replace them with a calibration of the actual units.

Driver conversion (REP 117): voltage NaN / outside [0, max_valid_voltage] -> NaN
(invalid); above the voltage at min_range -> -Inf (too close); below the voltage at
max_range -> +Inf (nothing in range); otherwise the distance.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

# (distance cm, voltage V); first point = peak of the curve. chosen: approximate readings
# of the datasheet typical curves (white reflector).
_DATASHEET_POINTS: dict[str, tuple[tuple[float, float], ...]] = {
    # GP2D150A: 3-30 cm
    "GP2D150A": ((2.5, 2.85), (3, 2.60), (4, 2.05), (5, 1.70), (7, 1.30), (10, 0.97), (15, 0.70),
                 (20, 0.55), (25, 0.46), (30, 0.40)),
    # GP2D120: 4-30 cm
    "GP2D120": ((3, 3.05), (4, 2.75), (5, 2.30), (6, 2.00), (8, 1.55), (10, 1.27), (12, 1.08), (15, 0.88),
                (20, 0.67), (25, 0.54), (30, 0.45)),
    # GP2D12: 10-80 cm
    "GP2D12": ((8, 2.55), (10, 2.40), (15, 1.75), (20, 1.35), (25, 1.10), (30, 0.92), (40, 0.72), (50, 0.59),
               (60, 0.50), (70, 0.44), (80, 0.40)),
    # GP2Y0A21YK0F: 10-80 cm
    "GP2Y0A21YK0F": ((6, 3.15), (7, 3.00), (8, 2.75), (10, 2.30), (15, 1.65), (20, 1.30), (25, 1.08),
                     (30, 0.93), (40, 0.74), (50, 0.61), (60, 0.52), (70, 0.46), (80, 0.41)),
}
_RANGES_CM = {"GP2D150A": (3, 30), "GP2D120": (4, 30), "GP2D12": (10, 80), "GP2Y0A21YK0F": (10, 80)}

# chosen: which model sits where on the stabilised support (the thesis names no models,
# only "four SHARP of different characteristics, 3 to 80 cm together"), short to long.
DEFAULT_FRONT_MODELS = ("GP2D150A", "GP2D120", "GP2D12", "GP2Y0A21YK0F")
# chosen: the lateral sensors keep the heading square to the stair from ~10-80 cm.
DEFAULT_LATERAL_MODEL = "GP2Y0A21YK0F"


@dataclass(frozen=True)
class SharpCurve:
    """One SHARP model's calibration. Distances m, voltages V."""

    model: str
    distances: tuple[float, ...]      # increasing, first = peak
    voltages: tuple[float, ...]       # decreasing after the peak
    min_range: float
    max_range: float
    noise_voltage: float = 0.02       # V, 1-sigma output noise (chosen: typical ripple)
    field_of_view: float = 0.10       # rad (chosen: ~6 deg beam, spot of a few cm)
    max_valid_voltage: float = 3.6    # V, above: not a SHARP output (wiring fault / rail)
    foldback_at_zero: float = 0.4     # fraction of the peak voltage at 0 m

    def __post_init__(self) -> None:
        d, v = self.distances, self.voltages
        if len(d) < 3 or len(d) != len(v):
            raise ValueError(f"{self.model}: need >= 3 (distance, voltage) points")
        if any(b <= a for a, b in zip(d, d[1:])) or d[0] <= 0:
            raise ValueError(f"{self.model}: distances must be positive and increasing")
        if any(b >= a for a, b in zip(v, v[1:])):
            raise ValueError(f"{self.model}: voltages must decrease with distance after the peak")
        if not d[0] <= self.min_range < self.max_range <= d[-1] + 1e-12:
            raise ValueError(f"{self.model}: need peak <= min_range < max_range <= last point")

    # -- construction ---------------------------------------------------------------
    @staticmethod
    def from_datasheet(model: str, **overrides: Any) -> SharpCurve:
        if model not in _DATASHEET_POINTS:
            raise KeyError(f"unknown SHARP model {model!r}; known: {sorted(_DATASHEET_POINTS)}")
        pts = _DATASHEET_POINTS[model]
        lo, hi = _RANGES_CM[model]
        kw: dict[str, Any] = dict(model=model, distances=tuple(p[0] / 100 for p in pts),
                                  voltages=tuple(p[1] for p in pts), min_range=lo / 100, max_range=hi / 100)
        kw.update(overrides)
        return SharpCurve(**kw)

    @staticmethod
    def from_dict(cfg: Mapping[str, Any]) -> SharpCurve:
        """From YAML: ``{model: GP2D12}`` (datasheet curve) plus any field override;
        ``points: [[d_m, v], ...]`` replaces the curve (then min/max_range default to its ends)."""
        cfg = dict(cfg)
        model = str(cfg.pop("model", "custom"))
        pts = cfg.pop("points", None)
        known = {"min_range", "max_range", "noise_voltage", "field_of_view", "max_valid_voltage", "foldback_at_zero"}
        bad = set(cfg) - known
        if bad:
            raise ValueError(f"SHARP calibration: unknown keys {sorted(bad)}")
        over = {k: float(v) for k, v in cfg.items()}
        if pts is None:
            return SharpCurve.from_datasheet(model, **over)
        ds = tuple(float(p[0]) for p in pts)
        vs = tuple(float(p[1]) for p in pts)
        over.setdefault("min_range", ds[0])
        over.setdefault("max_range", ds[-1])
        return SharpCurve(model=model, distances=ds, voltages=vs, **over)

    # -- curve ----------------------------------------------------------------------
    @property
    def peak_distance(self) -> float:
        return self.distances[0]

    @property
    def peak_voltage(self) -> float:
        return self.voltages[0]

    def _segment(self, inv: float) -> int:
        """Index i such that 1/d lies between points i and i+1 (clamped to the ends)."""
        invs = [1.0 / d for d in reversed(self.distances)]  # increasing
        j = bisect.bisect_left(invs, inv)
        j = min(max(j, 1), len(invs) - 1)
        return len(self.distances) - 1 - j  # segment (i, i+1) in natural order

    def distance_to_voltage(self, distance: float) -> float:
        """Output voltage for a target at ``distance`` m (inf: nothing in view). Simulator side."""
        if math.isnan(distance):
            return math.nan
        if distance <= 0:
            return self.peak_voltage * self.foldback_at_zero
        if distance < self.peak_distance:
            f = distance / self.peak_distance
            return self.peak_voltage * (self.foldback_at_zero + (1 - self.foldback_at_zero) * f)
        inv = 0.0 if math.isinf(distance) else 1.0 / distance
        i = self._segment(inv)
        d0, d1 = self.distances[i], self.distances[i + 1]
        v0, v1 = self.voltages[i], self.voltages[i + 1]
        t = (inv - 1 / d0) / (1 / d1 - 1 / d0)
        return max(0.0, v0 + t * (v1 - v0))

    @property
    def voltage_at_min_range(self) -> float:
        return self.distance_to_voltage(self.min_range)

    @property
    def voltage_at_max_range(self) -> float:
        return self.distance_to_voltage(self.max_range)

    def voltage_to_distance(self, voltage: float) -> float:
        """Distance (m) for an output voltage with REP 117 semantics: NaN / -Inf / +Inf / d."""
        if not math.isfinite(voltage) or voltage < 0 or voltage > self.max_valid_voltage:
            return math.nan
        if voltage > self.voltage_at_min_range + 1e-12:
            return -math.inf
        if voltage < self.voltage_at_max_range - 1e-12:
            return math.inf
        vs, ds = self.voltages, self.distances
        for i in range(len(vs) - 1):
            if vs[i] + 1e-12 >= voltage >= vs[i + 1] - 1e-12:
                t = (voltage - vs[i]) / (vs[i + 1] - vs[i])
                inv = 1 / ds[i] + t * (1 / ds[i + 1] - 1 / ds[i])
                return min(max(1.0 / inv, self.min_range), self.max_range)
        return math.nan  # unreachable with a valid curve

    def slope(self, distance: float) -> float:
        """dV/dd at ``distance`` (V/m, negative in the valid range), central difference."""
        h = max(1e-4, 1e-3 * distance)
        return (self.distance_to_voltage(distance + h) - self.distance_to_voltage(distance - h)) / (2 * h)

    def variance(self, distance: float) -> float:
        """Distance variance (m^2) at ``distance`` from the output noise: (sigma_V / |dV/dd|)^2."""
        if not math.isfinite(distance):
            return 0.0
        s = abs(self.slope(distance))
        return (self.noise_voltage / s) ** 2 if s > 0 else math.inf


def known_models() -> list[str]:
    return sorted(_DATASHEET_POINTS)
