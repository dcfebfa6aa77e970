"""From a decoded sensor-board frame to SI readings (the driver's core, no ROS).

:class:`SensorBoardConverter` holds the calibrations (SHARP curves, inclinometers), the
per-sensor filters and the fusion; ``convert(frame)`` returns a :class:`BoardReadings`.
Frames: ranges along +x of their sensor frame; roll/pitch REP 103 of the chassis and of
the front part; gamma nose-up positive (thesis chapter 5).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from b2p2_core.protocols import sensor_board as sb
from b2p2_core.sensors.inclinometer import DualAxisInclinometer, SingleAxisInclinometer, front_roll
from b2p2_core.sensors.range_filter import FusedRange, RangeFilter, SensorReading, fuse
from b2p2_core.sensors.sharp import DEFAULT_FRONT_MODELS, DEFAULT_LATERAL_MODEL, SharpCurve

FRONT_NAMES = ("front_0", "front_1", "front_2", "front_3")
LATERAL_NAMES = ("lateral_left", "lateral_right")


@dataclass
class BoardReadings:
    front: list[SensorReading]
    lateral: list[SensorReading]
    fused: FusedRange
    distance_from_nose: float          # m, fused minus the nose offset (REP 117 semantics); with a
                                       # geometry and the front inclinometer faulty: NaN; no geometry: fused
    chassis_roll: float                # rad, REP 103
    chassis_pitch: float
    chassis_variance: tuple[float, float]
    chassis_valid: bool
    front_roll: float
    front_pitch: float                 # rad, REP 103 (= -gamma)
    gamma: float                       # rad, nose-up
    front_variance: tuple[float, float]
    front_valid: bool
    servo_angle: float                 # rad (NaN unknown)
    flags: int
    warnings: list[str] = field(default_factory=list)


def nose_offset(gamma: float, elongation: float, axle_2_3_min: float, pulley_radius: float,
                support_x: float, axle_1_2: float) -> float:
    """Horizontal distance (m) from the level IR support to the robot's nose.

    The support sits near axle 2 and is kept level; the nose is the front of pulley 3,
    (L2 + l) along the front part (inclined by gamma) plus the pulley radius.
    """
    return (axle_2_3_min + elongation) * math.cos(gamma) + pulley_radius - (support_x - axle_1_2)


class SensorBoardConverter:
    def __init__(self, front_curves: Sequence[SharpCurve], lateral_curves: Sequence[SharpCurve],
                 chassis: DualAxisInclinometer, front: SingleAxisInclinometer,
                 filter_window: int = 5, outlier_threshold: float = 0.05) -> None:
        if len(front_curves) != 4 or len(lateral_curves) != 2:
            raise ValueError("need 4 front and 2 lateral SHARP curves")
        self.front_curves = list(front_curves)
        self.lateral_curves = list(lateral_curves)
        self.chassis = chassis
        self.front = front
        self.filters = [RangeFilter(filter_window, outlier_threshold) for _ in range(6)]
        self.invalid_readings = 0
        self.nose_distance_invalid = 0   # frames whose nose-referenced distance was unavailable (front fault)
        self._ir: tuple[list[SensorReading], list[SensorReading], FusedRange] | None = None  # last IR readings

    @staticmethod
    def from_config(cfg: Mapping[str, Any]) -> SensorBoardConverter:
        """``cfg``: front_models[4], lateral_models[2], calibration {front_0: {...}, ...,
        chassis_inclinometer: {...}, front_inclinometer: {...}}, filter_window, outlier_threshold."""
        cal = dict(cfg.get("calibration") or {})
        fm = list(cfg.get("front_models") or DEFAULT_FRONT_MODELS)
        lm = list(cfg.get("lateral_models") or [DEFAULT_LATERAL_MODEL] * 2)
        if len(fm) != 4 or len(lm) != 2:
            raise ValueError("front_models needs 4 names, lateral_models 2")

        def curve(name: str, model: str) -> SharpCurve:
            over = dict(cal.get(name) or {})
            over.setdefault("model", model)
            return SharpCurve.from_dict(over)

        return SensorBoardConverter(
            [curve(n, m) for n, m in zip(FRONT_NAMES, fm)], [curve(n, m) for n, m in zip(LATERAL_NAMES, lm)],
            DualAxisInclinometer.from_dict(cal.get("chassis_inclinometer") or {}),
            SingleAxisInclinometer.from_dict(cal.get("front_inclinometer") or {}),
            int(cfg.get("filter_window", 5)), float(cfg.get("outlier_threshold", 0.05)))

    def reset_filters(self) -> None:
        for f in self.filters:
            f.reset()
        self._ir = None

    @property
    def outliers(self) -> int:
        return sum(f.outliers for f in self.filters)

    def _range(self, k: int, curve: SharpCurve, mv: int, usable: bool) -> SensorReading:
        raw = math.nan if (mv == sb.INVALID_MV or not usable) else curve.voltage_to_distance(mv / 1000.0)
        if math.isnan(raw):
            self.invalid_readings += 1
        return self._held(curve, self.filters[k].update(raw))

    @staticmethod
    def _held(curve: SharpCurve, d: float) -> SensorReading:
        return SensorReading(d, curve.variance(d) if math.isfinite(d) else 0.0, curve.min_range, curve.max_range)

    def convert(self, frame: sb.SensorFrame, elongation: float = 0.1, geometry: Mapping[str, float] | None = None,
                ) -> BoardReadings:
        warn: list[str] = []
        fl = frame.flags
        ir_ok = not (fl & (sb.FLAG_IR_WARMUP | sb.FLAG_SUPPLY_LOW))
        if not ir_ok:
            warn.append("IR readings unusable (warm-up or low supply)")
        if fl & sb.FLAG_IR_STALE and self._ir is not None:
            # repeated reading (4 frames in 5: the SHARPs refresh at 25 Hz): the filters are
            # not fed twice, so the readings and their fusion are those of the last fresh one
            front, lateral, fused = self._ir
        else:
            if fl & sb.FLAG_IR_STALE:  # no fresh reading yet: the filters' (initial) values
                front = [self._held(self.front_curves[k], self.filters[k].value) for k in range(4)]
                lateral = [self._held(self.lateral_curves[k], self.filters[4 + k].value) for k in range(2)]
            else:
                front = [self._range(k, c, mv, ir_ok)
                         for k, (c, mv) in enumerate(zip(self.front_curves, frame.ir_front_mv))]
                lateral = [self._range(4 + k, c, mv, ir_ok)
                           for k, (c, mv) in enumerate(zip(self.lateral_curves, frame.ir_lateral_mv))]
            fused = fuse(front)
            self._ir = (front, lateral, fused)

        c_ok = not fl & sb.FLAG_CHASSIS_INCLINOMETER_FAULT
        roll, pitch, clipped = self.chassis.raw_to_angles(*frame.chassis_raw)
        if clipped:
            warn.append("chassis inclinometer reading beyond 1 g (clipped)")
        cvar = self.chassis.angle_variance(roll, pitch)
        f_ok = not fl & sb.FLAG_FRONT_INCLINOMETER_FAULT
        gamma, fclip = self.front.raw_to_gamma(frame.front_raw)
        if fclip:
            warn.append("front inclinometer reading beyond 1 g (clipped)")
        _, sy = self.chassis.raw_to_sines(*frame.chassis_raw)
        froll = front_roll(sy, -gamma)
        fvar = (cvar[0], self.front.gamma_variance(gamma))
        if not c_ok:
            warn.append("chassis inclinometer fault flag")
        if not f_ok:
            warn.append("front inclinometer fault flag")

        g = geometry or {}
        if not g or not fused.valid:
            dn = fused.distance
        elif not f_ok:
            # nose reference wanted but gamma unknown: the nose offset cannot be computed, and the
            # sensor-referenced value would silently mean something else: invalid (NaN)
            dn = math.nan
            self.nose_distance_invalid += 1
            warn.append("ir/distance invalid: nose offset needs the front inclinometer (fault flag)")
        else:
            off = nose_offset(gamma, elongation, g["axle_2_3_min"], g["pulley_radius"], g["support_x"], g["axle_1_2"])
            dn = fused.distance - off
            dn = dn if dn >= 0 else -math.inf
        return BoardReadings(front, lateral, fused, dn, roll, pitch, cvar, c_ok, froll, -gamma, gamma, fvar, f_ok,
                             frame.servo_angle_rad, fl, warn)
