"""The tension servo's interface: its tuning, inputs, outputs and their constants.

Angles in rad, lengths in m, rates in rad/s and m/s, times in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..drive import TrackSpeeds
from ..robot import Robot

MODE_KEEP = 0
MODE_TENSIONED = 1
MODE_RELAXED = 2
COMMAND_POSITION = 0
COMMAND_RATE = 1

# Bits of ServoState.active_limits (identical to b2p2_msgs/TensionState LIMIT_*).
LIMIT_NONE = 0
LIMIT_THETA_LOWER = 1
LIMIT_THETA_UPPER = 2
LIMIT_THETA_RATE = 4
LIMIT_ELONGATION_LOWER = 8
LIMIT_ELONGATION_UPPER = 16
LIMIT_ELONGATION_RATE = 32
LIMIT_TRACK_MIN = 64
LIMIT_TRACK_MAX = 128

# Relaxed-mode targets sit this fraction of perimeter_margin inside the band edges.
TARGET_INSET = 0.25

# Motor modes (identical to b2p2_msgs/MotorCommand MODE_*).
MOTOR_DISABLED = 0
MOTOR_VELOCITY = 1
MOTOR_POSITION = 2
MOTOR_HOLD = 3


@dataclass(frozen=True)
class ServoConfig:
    """Tuning of the servo. Rates in rad/s and m/s, times in s, lengths in m."""

    rate_hz: float = 100.0
    theta_rate_max: float = 1.0
    elongation_rate_max: float = 0.05
    perimeter_margin: float = 0.0005
    feedback_latency: float = 0.03
    joint_timeout: float = 0.2
    command_timeout: float = 0.5
    cmd_vel_timeout: float = 0.5
    tensioned_theta_margin: float = 0.01
    sync_tolerance: float = 1e-4
    max_track_speed: float = 1.5
    max_track_acceleration: float = 3.0
    initial_mode: int = MODE_TENSIONED
    bisection_steps: int = 14

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz

    def validated(self, robot: Robot) -> ServoConfig:
        """Raise ValueError on an inconsistent configuration; returns self."""
        if not self.rate_hz > 0.0:
            raise ValueError("rate_hz must be > 0")
        for name in ("theta_rate_max", "elongation_rate_max", "max_track_speed"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0")
        for name in ("perimeter_margin", "feedback_latency", "joint_timeout", "command_timeout",
                     "cmd_vel_timeout", "tensioned_theta_margin", "sync_tolerance", "max_track_acceleration"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0")
        lo = robot.track_min_length + self.perimeter_margin
        hi = robot.track_max_length - self.perimeter_margin
        if not lo < robot.track_nominal_length < hi:
            raise ValueError("perimeter_margin leaves no room around the nominal track length")
        if self.initial_mode not in (MODE_TENSIONED, MODE_RELAXED):
            raise ValueError("initial_mode must be MODE_TENSIONED or MODE_RELAXED")
        return self


@dataclass(frozen=True)
class FrontPartInput:
    """One FrontPartCommand: mode switch S, command type, C_θ, C_l (NaN = keep), rates."""

    mode: int = MODE_KEEP
    command_type: int = COMMAND_POSITION
    theta: float = math.nan
    elongation: float = math.nan
    theta_rate: float = 0.0
    elongation_rate: float = 0.0
    source: str = ""


@dataclass(frozen=True)
class MotorOutput:
    """Command of one motor: MOTOR_* mode, set-point (SI), velocity limit (SI, 0 = own limit)."""

    name: str
    mode: int
    setpoint: float
    velocity_limit: float = 0.0


@dataclass(frozen=True)
class ServoState:
    """Everything the servo knows after a tick (mirrors b2p2_msgs/TensionState)."""

    mode: int
    theta_command: float
    elongation_command: float
    theta_setpoint: float
    elongation_setpoint: float
    theta_measured: float
    elongation_measured: float
    perimeter: float
    perimeter_setpoint: float
    perimeter_min: float
    perimeter_max: float
    slack: float
    elongation_band_low: float
    elongation_band_high: float
    active_limits: int
    holding: bool
    hold_reason: str
    violations: int
    motors: tuple[MotorOutput, ...]
    tracks: TrackSpeeds
    retensioning: bool
    step_fraction: float
