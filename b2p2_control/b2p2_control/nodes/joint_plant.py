"""joint_plant: a simple plant of B2P2's four motors, for tests and for running without a simulator.

Consumes actuators/command (b2p2_msgs/ActuatorCommand) and publishes joint_states
(sensor_msgs/JointState: left_track_joint, right_track_joint in rad and rad/s of the drive
pulley, front_joint θ in rad, elongation_joint l in m). Each motor is a
b2p2_core.servo.MotorModel: position mode = first-order approach with a clipped speed
(never overshoots), velocity mode = first-order velocity, hold = stop, disabled = coast.
Like a motor board, it holds every motor when actuators/command has been silent for
``command_timeout`` seconds. No contact, no load, no track: the simulator (b2p2_sim)
does that.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

EPILOG = "Example: joint_plant --ros-args -p initial_theta:=0.3 -p tau_front:=0.03"

PARAMETERS = {
    "rate_hz": (200.0, "integration rate, Hz", (1.0, 2000.0)),
    "publish_rate_hz": (100.0, "joint_states rate, Hz", (1.0, 1000.0)),
    "tau_tracks": (0.05, "track motors' velocity time constant, s", (0.0, 5.0)),
    "tau_front": (0.02, "front-part position loop time constant, s", (0.0, 5.0)),
    "tau_elongation": (0.02, "lead-screw position loop time constant, s", (0.0, 5.0)),
    "initial_theta": (0.0, "θ at start, rad", (-3.0, 3.0)),
    "initial_elongation": (-1.0, "l at start, m (< 0: f(initial_theta), the tensioned posture)", (-1.0, 1.0)),
    "command_timeout": (0.5, "hold all motors when actuators/command is silent this long, s (0 = never)",
                        (0.0, 600.0)),
}


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="joint_plant", description=__doc__.split("\n\n")[0], epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args

    raw = list(sys.argv if argv is None else ["joint_plant", *argv])
    parse_args(remove_ros_args(raw)[1:])

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init(args=raw)
    node = None
    try:
        node = JointPlantNode()
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        try:
            ex.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


def _node_base():
    from rclpy.node import Node

    return Node


class JointPlantNode(_node_base()):  # type: ignore[misc]
    def __init__(self) -> None:
        from b2p2_msgs.msg import ActuatorCommand
        from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
        from sensor_msgs.msg import JointState

        from b2p2_core import servo as S
        from b2p2_core import tension
        from b2p2_core.robot import load_robot

        super().__init__("joint_plant")
        for name, (default, desc, rng) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(
                description=desc, read_only=True,
                floating_point_range=[FloatingPointRange(from_value=rng[0], to_value=rng[1])]))
        p = {n: self.get_parameter(n).value for n in PARAMETERS}
        self.robot = r = load_robot()
        self.S = S
        th0 = min(max(p["initial_theta"], r.front.lower), r.front.upper)
        el0 = p["initial_elongation"]
        if el0 < 0.0:
            el0 = float(tension.tensioned_elongation(r, th0))
        el0 = min(max(el0, r.elongation.lower), r.elongation.upper)
        self.motors = {
            r.left_track_joint: S.MotorModel(0.0, tau=p["tau_tracks"], max_velocity=r.max_track_speed),
            r.right_track_joint: S.MotorModel(0.0, tau=p["tau_tracks"], max_velocity=r.max_track_speed),
            r.front.name: S.MotorModel(th0, tau=p["tau_front"], max_velocity=r.front.velocity,
                                       lower=r.front.lower, upper=r.front.upper),
            r.elongation.name: S.MotorModel(el0, tau=p["tau_elongation"], max_velocity=r.elongation.velocity,
                                            lower=r.elongation.lower, upper=r.elongation.upper),
        }
        self.command_timeout = p["command_timeout"]
        self.t_command = -math.inf
        self.rejected = 0
        self._JointState = JointState
        self.pub = self.create_publisher(JointState, "joint_states", 10)
        self.create_subscription(ActuatorCommand, "actuators/command", self._on_command, 10)
        self._last = time.monotonic()
        self.create_timer(1.0 / p["rate_hz"], self._integrate)
        self.create_timer(1.0 / p["publish_rate_hz"], self._publish)
        self.get_logger().info(f"joint plant: θ0 = {th0:.3f} rad, l0 = {el0:.4f} m")

    def _on_command(self, msg) -> None:
        S = self.S
        for m in msg.motors:
            motor = self.motors.get(m.name)
            if motor is None or m.mode not in (S.MOTOR_DISABLED, S.MOTOR_VELOCITY, S.MOTOR_POSITION, S.MOTOR_HOLD) \
                    or not math.isfinite(m.setpoint) or not math.isfinite(m.velocity_limit):
                self.rejected += 1
                continue
            # Tracks: belt speed in m/s; the model runs in belt units, published as pulley rad.
            motor.command(m.mode, m.setpoint, max(0.0, m.velocity_limit))
        self.t_command = time.monotonic()

    def _integrate(self) -> None:
        now = time.monotonic()
        h = min(now - self._last, 0.1)
        self._last = now
        if self.command_timeout > 0.0 and now - self.t_command > self.command_timeout:
            for motor in self.motors.values():
                if motor.mode != self.S.MOTOR_HOLD:
                    motor.command(self.S.MOTOR_HOLD, 0.0)
        for motor in self.motors.values():
            motor.advance(h)

    def _publish(self) -> None:
        r = self.robot
        msg = self._JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        names = [r.left_track_joint, r.right_track_joint, r.front.name, r.elongation.name]
        msg.name = names
        pos, vel = [], []
        for n in names:
            m = self.motors[n]
            k = 1.0 / r.pulley_radius if n in (r.left_track_joint, r.right_track_joint) else 1.0
            pos.append(m.position * k)
            vel.append(m.velocity * k)
        msg.position, msg.velocity = pos, vel
        self.pub.publish(msg)


if __name__ == "__main__":
    sys.exit(main())
