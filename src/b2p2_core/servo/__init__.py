"""The track-tension servo of B2P2 (thesis §3.1.1.3, Fig. 3.5), pure Python, no ROS.

- :mod:`.config`: the tuning (ServoConfig), inputs, outputs, state and their constants;
- :mod:`.guarantee`: the feasible set, the reachable box, the admissibility of a step;
- :mod:`.law`: TensionServo, the law and its watchdog, stepped once per period;
- :mod:`.motor_model`: MotorModel, a motor with its own loop (the plant of the tests).

Angles in rad, lengths in m, times in s from one monotonic clock.
"""

from .config import (
    COMMAND_POSITION,
    COMMAND_RATE,
    LIMIT_ELONGATION_LOWER,
    LIMIT_ELONGATION_RATE,
    LIMIT_ELONGATION_UPPER,
    LIMIT_NONE,
    LIMIT_THETA_LOWER,
    LIMIT_THETA_RATE,
    LIMIT_THETA_UPPER,
    LIMIT_TRACK_MAX,
    LIMIT_TRACK_MIN,
    MODE_KEEP,
    MODE_RELAXED,
    MODE_TENSIONED,
    MOTOR_DISABLED,
    MOTOR_HOLD,
    MOTOR_POSITION,
    MOTOR_VELOCITY,
    TARGET_INSET,
    FrontPartInput,
    MotorOutput,
    ServoConfig,
    ServoState,
)
from .law import TensionServo
from .motor_model import MotorModel

__all__ = [
    "COMMAND_POSITION", "COMMAND_RATE", "MODE_KEEP", "MODE_RELAXED", "MODE_TENSIONED",
    "LIMIT_NONE", "LIMIT_THETA_LOWER", "LIMIT_THETA_UPPER", "LIMIT_THETA_RATE", "LIMIT_ELONGATION_LOWER",
    "LIMIT_ELONGATION_UPPER", "LIMIT_ELONGATION_RATE", "LIMIT_TRACK_MIN", "LIMIT_TRACK_MAX",
    "MOTOR_DISABLED", "MOTOR_VELOCITY", "MOTOR_POSITION", "MOTOR_HOLD", "TARGET_INSET",
    "FrontPartInput", "MotorOutput", "ServoConfig", "ServoState", "TensionServo", "MotorModel",
]
