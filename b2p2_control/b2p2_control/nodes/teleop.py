"""`ros2 run b2p2_control teleop`: joystick (sensor_msgs/Joy on `joy`) -> B2P2 commands.

Publishes cmd_vel (geometry_msgs/Twist, or TwistStamped with publish_stamped_twist),
front_part/command (b2p2_msgs/FrontPartCommand: theta rate or position, elongation in
relaxed mode, the tensioned/relaxed switch), emergency_stop (std_msgs/Bool, reliable,
transient_local), and calls stair_climber/engage (b2p2_msgs/srv/EngageClimber).
teleop_twist_joy's parameter names for propulsion (enable_button, enable_turbo_button,
axis_linear.x, scale_linear.x, scale_linear_turbo.x, axis_angular.yaw, ...).
Safety: on enable release, joystick loss (joy/connected false) or no Joy for
joy_timeout s, exactly one zero command (Twist and zero-rate front command), never a
repetition of the last command. Logic: b2p2_core.teleop. Mappings: config/teleop_*.yaml.
Named postures (postures, posture_buttons; config/postures.yaml): a press, enable held,
moves the front part there along a path of the planner (plan_path), in relaxed mode
(b2p2_control.posture_mover); enable released, a front-part axis moved or the joystick
lost stops it where it is.
Idle costs nothing: the robot's state (front_part/state, stair_climber/state) is followed
and the Joy timeout checked only while a joystick is in use (from its first Joy message
until it is lost or times out); the node runs on the wall clock like the joystick.
"""

from __future__ import annotations

import math
import sys
import time

from geometry_msgs.msg import Twist, TwistStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Joy
from std_msgs.msg import Bool

from b2p2_control.node_runtime import node_main
from b2p2_control.parameters import ParameterTable, declare_table, load_table
from b2p2_control.posture_mover import PostureMover
from b2p2_core.postures import load_postures
from b2p2_core.teleop import TeleopConfig, TeleopLogic, TeleopOutput
from b2p2_msgs.msg import ClimberState, FrontPartCommand, TensionState
from b2p2_msgs.srv import EngageClimber

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the node's own parameters (not TeleopConfig's)
NODE_ONLY = ("publish_stamped_twist", "frame", "check_rate", "postures_file")
PARAMETERS: ParameterTable = load_table("b2p2_control", "teleop")


class Teleop(Node):
    def __init__(self) -> None:
        super().__init__("teleop")
        values = declare_table(self, PARAMETERS, read_only=NODE_ONLY)
        self.stamped, self.frame, rate, postures_file = (values.pop(name) for name in NODE_ONLY)
        self.logic = TeleopLogic(TeleopConfig.from_dict(values))
        postures = load_postures(postures_file or None)
        unknown = [n for n, b in zip(self.logic.cfg.postures, self.logic.cfg.posture_buttons) if n not in postures]
        if unknown:
            raise ValueError(f"postures {unknown} are not in the postures file (it has {sorted(postures)})")
        self._front_measured: tuple[float, float] | None = None
        self.pub_front = self.create_publisher(FrontPartCommand, "front_part/command", 10)
        self.postures = PostureMover(self, self.pub_front.publish, postures, lambda: self._front_measured,
                                     self._posture_done)
        self.add_on_set_parameters_callback(self._on_params)
        self.pub_twist = self.create_publisher(TwistStamped if self.stamped else Twist, "cmd_vel", 10)
        self.pub_estop = self.create_publisher(Bool, "emergency_stop", LATCHED)
        self.engage_client = self.create_client(EngageClimber, "stair_climber/engage")
        self.create_subscription(Joy, "joy", self._on_joy, 10)
        self.create_subscription(Bool, "joy/connected", self._on_connected, LATCHED)
        self.check_period = 1.0 / rate
        self._in_use: list = []  # the state subscriptions, which exist while a joystick is in use
        self._check = None  # the Joy-timeout check, running while a joystick is in use
        self.zero_commands = 0
        self.get_logger().info(f"teleop: enable button {self.logic.cfg.enable_button}, "
                               f"joy timeout {self.logic.cfg.joy_timeout:.2f} s")

    def _on_params(self, params) -> SetParametersResult:
        # TeleopConfig's fields are the table's names with "_" for teleop_twist_joy's "."
        current = {name: getattr(self.logic.cfg, name.replace(".", "_")) for name in PARAMETERS
                   if name not in NODE_ONLY}
        for p in params:
            if p.name in current:
                current[p.name] = p.value
        try:
            cfg = TeleopConfig.from_dict(current)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.logic.cfg = cfg
        return SetParametersResult(successful=True)

    # -- a joystick in use ------------------------------------------------------
    def _start_following(self) -> None:
        """First Joy of a session: follow the robot's state and check the Joy timeout."""
        if self._in_use:
            return
        self.get_logger().info("joystick in use: following the robot's state")
        self._in_use = [self.create_subscription(TensionState, "front_part/state", self._on_tension, 10),
                        self.create_subscription(ClimberState, "stair_climber/state", self._on_climber, 10)]
        if self._check is None:
            self._check = self.create_timer(self.check_period, self._tick)
        else:
            self._check.reset()

    def _stop_following(self) -> None:
        """Joystick lost or silent: nothing to do until the next Joy."""
        if self._in_use:
            self.get_logger().info("joystick not in use")
        for sub in self._in_use:
            self.destroy_subscription(sub)
        self._in_use = []
        self._front_measured = None  # no longer followed: not known until the next session
        self.postures.cancel("the joystick is not in use")
        if self._check is not None:
            self._check.cancel()

    # -- inputs ------------------------------------------------------------------
    def _on_joy(self, msg: Joy) -> None:
        self._start_following()
        self._apply(self.logic.on_joy(list(msg.axes), list(msg.buttons), time.monotonic()))

    def _on_connected(self, msg: Bool) -> None:
        if not msg.data:
            self._apply(self.logic.on_joy_lost(time.monotonic(), "joystick disconnected"))
            self._stop_following()

    def _on_tension(self, msg: TensionState) -> None:
        self.logic.set_measured(int(msg.mode), float(msg.elongation_measured))
        if math.isfinite(msg.theta_measured) and math.isfinite(msg.elongation_measured):
            self._front_measured = (float(msg.theta_measured), float(msg.elongation_measured))

    def _posture_done(self, name: str, ok: bool, message: str) -> None:
        self.logic.posture_ended()  # the mover has logged the outcome

    def _on_climber(self, msg: ClimberState) -> None:
        # a turn in place drives the tracks as an engagement does: the deadman and disengage apply
        self.logic.set_climber_engaged(bool(msg.engaged) or msg.state == ClimberState.STATE_TURNING)

    def _tick(self) -> None:
        self._apply(self.logic.on_tick(time.monotonic()))
        if not self.logic.active and time.monotonic() - self.logic.last_joy > self.logic.cfg.joy_timeout:
            self._stop_following()

    # -- outputs -----------------------------------------------------------------
    def _apply(self, out: TeleopOutput) -> None:
        if out.estop is not None:
            self.pub_estop.publish(Bool(data=out.estop))
            self.get_logger().warning("EMERGENCY STOP" if out.estop else "emergency stop released")
        if out.twist is not None:
            t = Twist()
            t.linear.x = out.twist.linear_x
            t.angular.z = out.twist.angular_z
            if self.stamped:
                ts = TwistStamped()
                ts.header.stamp = self.get_clock().now().to_msg()
                ts.header.frame_id = self.frame
                ts.twist = t
                self.pub_twist.publish(ts)
            else:
                self.pub_twist.publish(t)
        if out.front is not None:
            f = out.front
            m = FrontPartCommand(mode=f.mode, command_type=f.command_type, theta=f.theta, elongation=f.elongation,
                                 theta_rate=f.theta_rate, elongation_rate=f.elongation_rate, source="teleop")
            m.header.stamp = self.get_clock().now().to_msg()
            self.pub_front.publish(m)
        if out.posture_cancel:
            self.postures.cancel(out.posture_cancel)
        if out.posture:
            why_not = self.postures.start(out.posture)
            if why_not:
                self.logic.posture_ended()
                self.get_logger().warning(f"posture {out.posture}: {why_not}")
        if out.stop_reason:
            self.zero_commands += 1
            self.get_logger().info(f"stop: {out.stop_reason} (one zero command sent)")
        for e in out.events:
            self.get_logger().info(e)
        if out.engage is not None:
            self._engage(out.engage, out.descend)

    def _engage(self, engage: bool, descend: bool = False) -> None:
        if not self.engage_client.service_is_ready():
            self.get_logger().warning(f"stair_climber/engage not available: cannot "
                                      f"{'engage' if engage else 'disengage'}")
            return
        direction = EngageClimber.Request.DIRECTION_DOWN if descend else EngageClimber.Request.DIRECTION_UP
        fut = self.engage_client.call_async(EngageClimber.Request(engage=engage, source="teleop", direction=direction))

        def done(f) -> None:
            r = f.result()
            if r is None:
                self.get_logger().error("stair_climber/engage: no reply")
                return
            if engage and r.success:
                self.logic.set_climber_engaged(True)
            elif not engage:
                self.logic.set_climber_engaged(False)
            what = ("engage to descend" if descend else "engage") if engage else "disengage"
            text = f"stair climber {what}: {r.message or ('ok' if r.success else 'refused')}"
            if r.success:  # one call site per severity (rclpy refuses a change at the same site)
                self.get_logger().info(text)
            else:
                self.get_logger().warning(text)

        fut.add_done_callback(done)


main = node_main("teleop", __doc__, Teleop, parameters=PARAMETERS)


if __name__ == "__main__":
    sys.exit(main())
