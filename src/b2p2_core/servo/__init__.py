"""The track-tension servo of B2P2 (thesis §3.1.1.3, Fig. 3.5), pure Python, no ROS.

- :mod:`.config`: the tuning (ServoConfig), inputs, outputs, state and their constants;
- :mod:`.guarantee`: the feasible set, the reachable box, the admissibility of a step;
- :mod:`.law`: TensionServo, the law and its watchdog, stepped once per period;
- :mod:`.motor_model`: MotorModel, a motor with its own loop (the plant of the tests).

Angles in rad, lengths in m, times in s from one monotonic clock.
"""

from . import config
from .config import *  # noqa: F403  (the constants and dataclasses, listed in config.__all__)
from .law import TensionServo
from .motor_model import MotorModel

__all__ = [*config.__all__, "TensionServo", "MotorModel"]
