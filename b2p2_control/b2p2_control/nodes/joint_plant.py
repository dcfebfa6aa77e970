"""joint_plant: a simple plant of B2P2's four motors, for tests and for running without a simulator.

Consumes actuators/command (b2p2_msgs/ActuatorCommand) and publishes joint_states
(sensor_msgs/JointState: left_track_joint, right_track_joint in rad and rad/s of the drive
pulley, front_joint θ in rad, elongation_joint l in m). Each motor is a
b2p2_core.servo.MotorModel: position mode = first-order approach with a clipped speed
(never overshoots), velocity mode = first-order velocity, hold = stop, disabled = coast.
Like a motor board, it holds every motor when actuators/command has been silent for
``command_timeout`` seconds. No contact, no load, no track: the simulator (b2p2_sim)
does that.

Motor commands it cannot use (unknown motor name, unknown mode, non-finite set-point or
velocity limit) are ignored, counted (``rejected_motor_commands``), logged (throttled
warning) and reported on /diagnostics (diagnostic_msgs/DiagnosticArray, status
``joint_plant: motors``, every ``diagnostics_period`` s; WARN while rejections occur or
while the command timeout holds the motors). The counters are logged again on shutdown.
"""

from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState

from b2p2_control.drivers_common import diag_status
from b2p2_control.node_runtime import node_main
from b2p2_control.parameters import ParameterTable, declare_table, load_table
from b2p2_core import servo as S
from b2p2_core import tension
from b2p2_core.robot import load_robot
from b2p2_msgs.msg import ActuatorCommand

EPILOG = "Example: joint_plant --ros-args -p initial_theta:=0.3 -p tau_front:=0.03"


PARAMETERS: ParameterTable = load_table("b2p2_control", "joint_plant")


class JointPlantNode(Node):
    """Four b2p2_core.servo.MotorModel driven by actuators/command, published as joint_states."""

    def __init__(self) -> None:
        super().__init__("joint_plant")
        p = declare_table(self, PARAMETERS)
        self.robot = r = load_robot()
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
        self.commands = 0          # actuators/command messages received
        self.rejected = 0          # motor entries ignored (unknown name or mode, non-finite values)
        self.timeout_holds = 0     # times the command timeout put the motors on hold
        self.last_rejection = ""
        self._rejected_reported = 0
        self._timed_out = False
        self.pub = self.create_publisher(JointState, "joint_states", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(ActuatorCommand, "actuators/command", self._on_command, 10)
        self._last = time.monotonic()
        self.create_timer(1.0 / p["rate_hz"], self._integrate)
        self.create_timer(1.0 / p["publish_rate_hz"], self._publish)
        self.create_timer(p["diagnostics_period"], self._publish_diagnostics)
        self.get_logger().info(f"joint plant: θ0 = {th0:.3f} rad, l0 = {el0:.4f} m")

    def _on_command(self, msg) -> None:
        self.commands += 1
        for m in msg.motors:
            motor = self.motors.get(m.name)
            if motor is None:
                why = f"unknown motor '{m.name}'"
            elif m.mode not in (S.MOTOR_DISABLED, S.MOTOR_VELOCITY, S.MOTOR_POSITION, S.MOTOR_HOLD):
                why = f"'{m.name}': unknown mode {m.mode}"
            elif not math.isfinite(m.setpoint) or not math.isfinite(m.velocity_limit):
                why = f"'{m.name}': non-finite set-point {m.setpoint} or velocity limit {m.velocity_limit}"
            else:
                # Tracks: belt speed in m/s; the model runs in belt units, published as pulley rad.
                motor.command(m.mode, m.setpoint, max(0.0, m.velocity_limit))
                continue
            self.rejected += 1
            self.last_rejection = why
            self.get_logger().warning(f"rejected motor command ({self.rejected} so far): {why}",
                                      throttle_duration_sec=2.0)
        self.t_command = time.monotonic()

    def _integrate(self) -> None:
        now = time.monotonic()
        h = min(now - self._last, 0.1)
        self._last = now
        timed_out = self.command_timeout > 0.0 and now - self.t_command > self.command_timeout
        if timed_out and not self._timed_out:
            self.timeout_holds += 1
        self._timed_out = timed_out
        if timed_out:
            for motor in self.motors.values():
                if motor.mode != S.MOTOR_HOLD:
                    motor.command(S.MOTOR_HOLD, 0.0)
        for motor in self.motors.values():
            motor.advance(h)

    def _publish(self) -> None:
        r = self.robot
        msg = JointState()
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

    def counters(self) -> dict[str, object]:
        return {"commands": self.commands, "rejected_motor_commands": self.rejected,
                "last_rejection": self.last_rejection, "command_timeout_holds": self.timeout_holds,
                "holding_on_timeout": self._timed_out}

    def _publish_diagnostics(self) -> None:
        new = self.rejected - self._rejected_reported
        self._rejected_reported = self.rejected
        if new:
            level, text = DiagnosticStatus.WARN, f"{new} motor commands rejected (last: {self.last_rejection})"
        elif self._timed_out:
            level, text = DiagnosticStatus.WARN, "actuators/command silent: all motors hold"
        else:
            level, text = DiagnosticStatus.OK, "running"
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [diag_status("joint_plant: motors", "b2p2", level, text, self.counters())]
        self.pub_diag.publish(arr)

    def close(self) -> None:
        """Called by node_runtime on SIGINT / SIGTERM: log the counters."""
        self.get_logger().info("joint plant stopped: " + ", ".join(f"{k} {v}" for k, v in self.counters().items()
                                                                  if k != "last_rejection"))


# SIGINT / SIGTERM: stop spinning, log the counters (close()), then shut down.
main = node_main("joint_plant", __doc__, JointPlantNode, parameters=PARAMETERS, epilog=EPILOG)


if __name__ == "__main__":
    sys.exit(main())
