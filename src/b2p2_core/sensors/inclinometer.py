"""Inclinometers: raw ADC counts <-> angles (rad), with offset, scale and cross-axis terms.

Sensor model (a MEMS dual-axis inclinometer of the SCA100T kind, chosen: the thesis names
no part): each axis measures the sine of its own inclination above the horizontal,

    s = (sin a_x, sin a_y),   raw = offset + sensitivity * (C @ s)

with ``C`` the 2x2 cross-axis matrix (identity for an ideal sensor), ``offset`` and
``sensitivity`` in counts and counts per g. Defaults: 11-bit ADC, offset 1024 counts,
819 counts/g (SCA100T-D02 digital output, +-90 deg).

Chassis (REP 103, roll phi about x, pitch p about y, yaw free): the body x axis rises by
-p, so sin a_x = -sin p; the body y axis rises by a_y with sin a_y = cos p sin phi. Hence

    pitch = -asin(s_x),   roll = asin(s_y / cos pitch).

Front part, one axis along the front part's x: s = sin(gamma), gamma the front
inclination above the horizontal, nose-up positive (thesis chapter 5). Its REP 103 pitch
is -gamma; its roll is the chassis's (same hinge axis y) recomputed with its own pitch.
Readings beyond |s| > 1 (noise near +-90 deg) are clipped and flagged.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

DEFAULT_OFFSET = 1024.0
DEFAULT_SENSITIVITY = 819.0   # counts per g
RAW_MIN, RAW_MAX = 0, 2047


def _clip(x: float) -> tuple[float, bool]:
    if x > 1.0:
        return 1.0, True
    if x < -1.0:
        return -1.0, True
    return x, False


@dataclass(frozen=True)
class AxisCalibration:
    offset: float = DEFAULT_OFFSET
    sensitivity: float = DEFAULT_SENSITIVITY

    def __post_init__(self) -> None:
        if not (math.isfinite(self.offset) and math.isfinite(self.sensitivity)) or self.sensitivity == 0:
            raise ValueError("inclinometer: offset finite and sensitivity non-zero")


@dataclass(frozen=True)
class DualAxisInclinometer:
    """Chassis 2-axis inclinometer: raw (x, y) counts <-> (roll, pitch) rad, REP 103."""

    x: AxisCalibration = field(default_factory=AxisCalibration)
    y: AxisCalibration = field(default_factory=AxisCalibration)
    cross_axis: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 0.0), (0.0, 1.0))
    noise_counts: float = 1.5     # 1-sigma, counts (chosen)

    def __post_init__(self) -> None:
        (a, b), (c, d) = self.cross_axis
        if abs(a * d - b * c) < 1e-6:
            raise ValueError("inclinometer: singular cross-axis matrix")

    @staticmethod
    def from_dict(cfg: Mapping[str, Any]) -> DualAxisInclinometer:
        cfg = dict(cfg)
        off = cfg.pop("offset", [DEFAULT_OFFSET, DEFAULT_OFFSET])
        sen = cfg.pop("sensitivity", [DEFAULT_SENSITIVITY, DEFAULT_SENSITIVITY])
        cross = cfg.pop("cross_axis", [1.0, 0.0, 0.0, 1.0])
        noise = float(cfg.pop("noise_counts", 1.5))
        if cfg:
            raise ValueError(f"inclinometer calibration: unknown keys {sorted(cfg)}")
        if len(off) != 2 or len(sen) != 2 or len(cross) != 4:
            raise ValueError("inclinometer: offset[2], sensitivity[2], cross_axis[4] (row-major)")
        c = [float(v) for v in cross]
        return DualAxisInclinometer(AxisCalibration(float(off[0]), float(sen[0])),
                                    AxisCalibration(float(off[1]), float(sen[1])),
                                    ((c[0], c[1]), (c[2], c[3])), noise)

    def raw_to_sines(self, raw_x: float, raw_y: float) -> tuple[float, float]:
        ux = (raw_x - self.x.offset) / self.x.sensitivity
        uy = (raw_y - self.y.offset) / self.y.sensitivity
        (a, b), (c, d) = self.cross_axis
        det = a * d - b * c
        return (d * ux - b * uy) / det, (-c * ux + a * uy) / det

    def raw_to_angles(self, raw_x: float, raw_y: float) -> tuple[float, float, bool]:
        """(roll, pitch, clipped) in rad, REP 103 (pitch > 0 nose down)."""
        sx, sy = self.raw_to_sines(raw_x, raw_y)
        sx, cx = _clip(sx)
        pitch = -math.asin(sx)
        cp = math.cos(pitch)
        sr, cr = _clip(sy / cp if cp > 1e-9 else math.copysign(1.0, sy))
        return math.asin(sr), pitch, cx or cr

    def angles_to_raw(self, roll: float, pitch: float) -> tuple[float, float]:
        """Ideal raw counts (float, unrounded) for a chassis attitude; simulator side."""
        sx, sy = -math.sin(pitch), math.cos(pitch) * math.sin(roll)
        (a, b), (c, d) = self.cross_axis
        ux, uy = a * sx + b * sy, c * sx + d * sy
        return self.x.offset + self.x.sensitivity * ux, self.y.offset + self.y.sensitivity * uy

    def angle_variance(self, roll: float, pitch: float) -> tuple[float, float]:
        """(var roll, var pitch) rad^2 from the count noise (d asin grows near +-90 deg)."""
        cp = max(abs(math.cos(pitch)), 1e-3)
        cr = max(abs(math.cos(roll)), 1e-3)
        sp = (self.noise_counts / abs(self.x.sensitivity)) / cp
        sr = (self.noise_counts / abs(self.y.sensitivity)) / (cr * cp)
        return sr * sr, sp * sp


@dataclass(frozen=True)
class SingleAxisInclinometer:
    """Front-part inclinometer: raw counts <-> gamma (rad, nose-up positive, +-pi/2)."""

    axis: AxisCalibration = field(default_factory=AxisCalibration)
    noise_counts: float = 1.5

    @staticmethod
    def from_dict(cfg: Mapping[str, Any]) -> SingleAxisInclinometer:
        cfg = dict(cfg)
        ax = AxisCalibration(float(cfg.pop("offset", DEFAULT_OFFSET)), float(cfg.pop("sensitivity", DEFAULT_SENSITIVITY)))
        noise = float(cfg.pop("noise_counts", 1.5))
        if cfg:
            raise ValueError(f"inclinometer calibration: unknown keys {sorted(cfg)}")
        return SingleAxisInclinometer(ax, noise)

    def raw_to_gamma(self, raw: float) -> tuple[float, bool]:
        s, clipped = _clip((raw - self.axis.offset) / self.axis.sensitivity)
        return math.asin(s), clipped

    def gamma_to_raw(self, gamma: float) -> float:
        return self.axis.offset + self.axis.sensitivity * math.sin(gamma)

    def gamma_variance(self, gamma: float) -> float:
        s = (self.noise_counts / abs(self.axis.sensitivity)) / max(abs(math.cos(gamma)), 1e-3)
        return s * s


def quaternion_from_rpy(roll: float, pitch: float, yaw: float = 0.0) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the ZYX (yaw-pitch-roll) rotation, REP 103."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def front_roll(chassis_raw_y_sine: float, front_pitch: float) -> float:
    """Roll of the front part from the chassis y-axis sine (shared hinge axis) and its pitch."""
    cp = math.cos(front_pitch)
    s, _ = _clip(chassis_raw_y_sine / cp if abs(cp) > 1e-9 else math.copysign(1.0, chassis_raw_y_sine))
    return math.asin(s)
