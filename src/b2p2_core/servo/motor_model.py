"""A motor with its own position/velocity loop: the plant of the tension servo's tests and
of the joint_plant node. Positions in rad or m, velocities in rad/s or m/s, times in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .config import MOTOR_HOLD, MOTOR_POSITION, MOTOR_VELOCITY


@dataclass
class MotorModel:
    """A simple motor + its own position/velocity loop, for tests and the joint_plant node.

    Position mode: first-order approach to the set-point with time constant ``tau`` (s),
    the speed clipped to min(max_velocity, command velocity limit); it never overshoots
    (each joint moves monotonically towards its set-point, the servo's plant assumption).
    ``tau = 0`` gives a pure rate-limited motor. Velocity mode: first-order velocity with
    time constant ``tau``. Hold: stops where it is. Disabled: free, the velocity decays
    with ``tau``. Units: rad or m, /s.
    """

    position: float = 0.0
    velocity: float = 0.0
    tau: float = 0.02
    max_velocity: float = 1.0
    lower: float = -math.inf
    upper: float = math.inf
    mode: int = MOTOR_HOLD
    setpoint: float = 0.0
    velocity_limit: float = 0.0

    def command(self, mode: int, setpoint: float, velocity_limit: float = 0.0) -> None:
        if mode == MOTOR_HOLD and self.mode != MOTOR_HOLD:
            self.setpoint = self.position
        elif mode != MOTOR_HOLD:
            self.setpoint = setpoint
        self.mode, self.velocity_limit = mode, velocity_limit

    def advance(self, h: float) -> None:
        """Integrate over h seconds (exact for the first-order part, clipped speed)."""
        if h <= 0.0:
            return
        vmax = self.max_velocity
        if self.velocity_limit > 0.0:
            vmax = min(vmax, self.velocity_limit)
        if self.mode == MOTOR_POSITION:
            err = self.setpoint - self.position
            step = err if self.tau <= 0.0 else err * (1.0 - math.exp(-h / self.tau))
            step = max(-vmax * h, min(vmax * h, step))
            self.position += step
            self.velocity = step / h
        elif self.mode == MOTOR_VELOCITY:
            target = max(-vmax, min(vmax, self.setpoint))
            k = 1.0 if self.tau <= 0.0 else 1.0 - math.exp(-h / self.tau)
            v0 = self.velocity
            self.velocity = v0 + (target - v0) * k
            self.position += 0.5 * (v0 + self.velocity) * h
        elif self.mode == MOTOR_HOLD:
            self.velocity = 0.0
        else:  # disabled: coasts to rest
            k = 1.0 if self.tau <= 0.0 else math.exp(-h / self.tau)
            v0 = self.velocity
            self.velocity = v0 * k
            self.position += 0.5 * (v0 + self.velocity) * h
        if self.position < self.lower or self.position > self.upper:
            self.position = min(max(self.position, self.lower), self.upper)
            self.velocity = 0.0
