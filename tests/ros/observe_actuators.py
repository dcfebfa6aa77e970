"""Print every actuators/command as one line: '<wall s> <left m/s> <right m/s>' (tests)."""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException

from b2p2_msgs.msg import ActuatorCommand, MotorCommand


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("actuator_observer")

    def on_cmd(msg: ActuatorCommand) -> None:
        v = {m.name: (m.setpoint if m.mode == MotorCommand.MODE_VELOCITY else 0.0) for m in msg.motors}
        print(f"{time.time():.3f} {v.get('left_track_joint', 0.0):.4f} {v.get('right_track_joint', 0.0):.4f}", flush=True)

    node.create_subscription(ActuatorCommand, "actuators/command", on_cmd, 10)
    print("observer ready", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
