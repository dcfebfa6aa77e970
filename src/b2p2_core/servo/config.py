"""The tension servo's interface: its tuning, inputs, outputs and their constants.

Angles in rad, lengths in m, rates in rad/s and m/s, times in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..drive import TrackSpeeds
from ..robot import Robot

__all__ = [
    "COMMAND_POSITION", "COMMAND_RATE", "MODE_KEEP", "MODE_RELAXED", "MODE_TENSIONED",
    "LIMIT_NONE", "LIMIT_THETA_LOWER", "LIMIT_THETA_UPPER", "LIMIT_THETA_RATE", "LIMIT_ELONGATION_LOWER",
    "LIMIT_ELONGATION_UPPER", "LIMIT_ELONGATION_RATE", "LIMIT_TRACK_MIN", "LIMIT_TRACK_MAX",
    "MOTOR_DISABLED", "MOTOR_VELOCITY", "MOTOR_POSITION", "MOTOR_HOLD", "TARGET_INSET",
    "FrontPartInput", "MotorOutput", "ServoConfig", "ServoState",
]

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

    rate_hz: float = 100.0                 # Hz: the law's period is 1 / rate_hz
    theta_rate_max: float = 1.0            # rad/s: front-part rate limit
    elongation_rate_max: float = 0.05      # m/s: lead-screw rate limit
    perimeter_margin: float = 0.0005       # m kept inside [L_min, L_max] (noise + model error)
    feedback_latency: float = 0.03         # s: joint feedback age + command transport (reachable box)
    joint_timeout: float = 0.2             # s: older joint feedback holds all motors
    command_timeout: float = 0.5           # s of front-part command silence before the front holds (0 = never)
    cmd_vel_timeout: float = 0.5           # s of cmd_vel silence before the tracks hold (0 = never)
    tensioned_theta_margin: float = 0.01   # rad: tensioned |θ| kept this far inside f(θ) <= l_max
    sync_tolerance: float = 1e-4           # m: tensioned l further than this from f(θ) is re-tensioned
    max_track_speed: float = 1.5           # m/s: belt speed saturation (curvature kept)
    max_track_acceleration: float = 3.0    # m/s²: belt acceleration limit (0 = none)
    initial_mode: int = MODE_TENSIONED     # MODE_TENSIONED or MODE_RELAXED
    bisection_steps: int = 14              # bisections finding the largest admissible share of a θ step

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
