"""tension_servo: the track-tension servo of B2P2 (thesis Fig. 3.5), the one owner of motor commands.

Subscribes front_part/command (b2p2_msgs/FrontPartCommand), cmd_vel (geometry_msgs/Twist),
joint_states (sensor_msgs/JointState) and emergency_stop (std_msgs/Bool, reliable +
transient_local). Publishes, at the loop's rate (100 Hz by default), actuators/command
(b2p2_msgs/ActuatorCommand, all four motors); at ``state_rate`` (20 Hz by default, like
ros2_control's state_publish_rate) front_part/state (b2p2_msgs/TensionState), and at once
when the mode, the hold, the active limits or the violation count change; once a second
/diagnostics (diagnostic_msgs/DiagnosticArray).

The law, the guarantee (the hull perimeter stays within [L_min, L_max] along the executed
motion) and the watchdog live in b2p2_core.servo; this node is the ROS shell around it.
The control loop runs on its own thread with absolute deadlines (b2p2_control.precise_loop)
or, with loop:=timer, on an rclpy timer; each tick first takes the joint_states that came
since the last one (b2p2_control.polled_inputs: no callback per message; their stamps date
the samples), the other subscriptions run on the executor. Documentation:
b2p2_control/doc/tension_servo.md.
"""

from __future__ import annotations

import gc
import math
import re
import sys
import threading
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from b2p2_control.control_clock import ControlClock, create_periodic
from b2p2_control.node_runtime import node_main
from b2p2_control.parameters import ParameterTable, declare_table, load_table
from b2p2_control.polled_inputs import PolledInputs
from b2p2_control.precise_loop import LoopStats, PreciseLoop, try_realtime
from b2p2_core import servo as S
from b2p2_core.robot import load_robot
from b2p2_msgs.msg import ActuatorCommand, FrontPartCommand, MotorCommand, TensionState

EPILOG = ("Example: tension_servo --ros-args -p rate_hz:=100.0 -p initial_mode:=relaxed "
          "--params-file b2p2_control/config/tension_servo.yaml")


PARAMETERS: ParameterTable = load_table("b2p2_control", "tension_servo")
#: s: a joint_states stamp further than this from the node's clock is on another clock
FOREIGN_STAMP_AGE = 60.0
RUNTIME_FIXED = {"loop", "realtime_priority", "executor_priority", "robot_description"}


def _on_started(node: TensionServoNode) -> None:
    # After the node exists, so the DDS threads created so far keep their normal policy;
    # in simulation, time waits for the servo (lockstep): no real-time scheduling there.
    priority = 0 if node.clock.simulated else int(node.get_parameter("executor_priority").value)
    node.executor_scheduler = try_realtime(priority)
    loop = node._loop
    if loop is not None:
        loop.scheduled.wait(2.0)
    policies = {"executor": node.executor_scheduler, "control loop": loop.scheduler if loop else "rclpy timer"}
    refused = {k: v for k, v in policies.items() if "refused" in v}
    if refused:
        node.get_logger().warning("real-time scheduling refused: " + "; ".join(f"{k} {v}" for k, v in refused.items())
                                  + " (grant CAP_SYS_NICE or an rtprio limit for SCHED_FIFO)")
    else:
        node.get_logger().info("scheduling: " + "; ".join(f"{k} {v}" for k, v in policies.items()))
    # Objects created at start-up (modules, the node) never become garbage: keep them out
    # of the cyclic collector, whose full passes would otherwise pause the loop thread.
    gc.collect()
    gc.freeze()


class TensionServoNode(Node):
    """ROS shell of b2p2_core.servo.TensionServo."""

    def __init__(self) -> None:
        super().__init__("tension_servo")
        declare_table(self, PARAMETERS, read_only=RUNTIME_FIXED,
                      constraints={"initial_mode": "tensioned | relaxed", "loop": "thread | timer"})
        path = self.get_parameter("robot_description").value
        self.robot = load_robot(path or None)
        self._lock = threading.Lock()
        self.servo = S.TensionServo(self.robot, self._config_from_parameters({}))
        self.add_on_set_parameters_callback(self._on_parameters)
        self.unknown_joint_messages = 0
        self.callback_errors = 0
        self.foreign_stamps = 0  # joint_states stamped on another clock (ignored stamps)
        self._ages: list[float] = []  # joint_states age at reception (stamp vs this clock), s
        self._held_stamp = (math.nan, math.nan)  # (stamp, measured_at) of the newest joint_states, s

        self._out_cmd = ActuatorCommand()
        self._out_cmd.header.frame_id = "base_link"
        self._out_state = TensionState()
        self._out_state.header.frame_id = "base_link"
        self._hold_reason: str | None = None   # the last tick's, raw
        self._state_every = self._ticks_per_state({})  # ticks between two front_part/state
        self._state_ticks = 0  # ticks since the last front_part/state
        self._state_key: tuple | None = None  # (mode, holding, limits, violations) last published
        self.pub_cmd = self.create_publisher(ActuatorCommand, "actuators/command", 10)
        self.pub_state = self.create_publisher(TensionState, "front_part/state", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        inputs = MutuallyExclusiveCallbackGroup()
        self.create_subscription(FrontPartCommand, "front_part/command", self._guard(self._on_command), 10, callback_group=inputs)
        self.create_subscription(Twist, "cmd_vel", self._guard(self._on_twist), 10, callback_group=inputs)
        # joint_states come at the loop's rate: each tick takes them (b2p2_control.polled_inputs)
        # instead of a callback waking the executor for each; their stamps date them
        self.polled = PolledInputs(self)
        self.sub_joints = self.polled.topic(JointState, "joint_states", qos_profile_sensor_data, lambda: 0.0)
        self._on_joints_guarded = self._guard(self._on_joints)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(Bool, "emergency_stop", self._guard(self._on_estop), latched, callback_group=inputs)

        self._last_state = None
        self._hold_logged = ""
        self.executor_scheduler = "not set"
        period = 1.0 / self.get_parameter("rate_hz").value
        self.loop_kind = self.get_parameter("loop").value
        # In simulation the loop ticks on simulated time (an rclpy timer on the /clock-driven
        # clock) and every watchdog age is simulated seconds: the simulator holds time while
        # this node lags, so load slows the run down and never changes it.
        self.clock = ControlClock(self)
        if self.clock.simulated and self.loop_kind != "timer":
            self.get_logger().info("use_sim_time: the control loop runs on a timer of simulated time")
            self.loop_kind = "timer"

        if self.loop_kind == "timer":
            self._loop = None
            self._timer_stats = LoopStats()
            self._timer_stats.nominal = period
            self._timer_last: float | None = None
            self._timer = create_periodic(self, period, self._on_timer)
        else:
            self._loop = PreciseLoop(period, self._tick, realtime_priority=self.get_parameter("realtime_priority").value,
                                     name="tension_servo_loop")
            self._loop.start()
        self._diag_timer = create_periodic(self, self.get_parameter("diagnostics_period").value,
                                           self._publish_diagnostics)
        self.get_logger().info(
            f"tension servo at {1.0 / period:.0f} Hz ({self.loop_kind} loop, {self.clock.describe()}), mode "
            f"{'tensioned' if self.servo.mode == S.MODE_TENSIONED else 'relaxed'}, perimeter in "
            f"[{self.robot.track_min_length:.4f}, {self.robot.track_max_length:.4f}] m")

    # ----------------------------------------------------------------- parameters
    def _config_from_parameters(self, overrides: dict[str, Any]):
        def value(name: str) -> Any:
            return overrides[name] if name in overrides else self.get_parameter(name).value

        mode = value("initial_mode")
        if mode not in ("tensioned", "relaxed"):
            raise ValueError("initial_mode must be 'tensioned' or 'relaxed'")
        if value("loop") not in ("thread", "timer"):
            raise ValueError("loop must be 'thread' or 'timer'")
        if value("elongation_rate_max") > self.robot.elongation.velocity + 1e-12:
            raise ValueError(f"elongation_rate_max above the lead screw's {self.robot.elongation.velocity} m/s")
        if value("theta_rate_max") > self.robot.front.velocity + 1e-12:
            raise ValueError(f"theta_rate_max above the front motor's {self.robot.front.velocity} rad/s")
        if value("max_track_speed") > self.robot.max_track_speed + 1e-12:
            raise ValueError(f"max_track_speed above the robot's {self.robot.max_track_speed} m/s")
        return S.ServoConfig(
            rate_hz=value("rate_hz"), theta_rate_max=value("theta_rate_max"),
            elongation_rate_max=value("elongation_rate_max"), perimeter_margin=value("perimeter_margin"),
            feedback_latency=value("feedback_latency"), joint_timeout=value("joint_timeout"),
            command_timeout=value("command_timeout"), cmd_vel_timeout=value("cmd_vel_timeout"),
            tensioned_theta_margin=value("tensioned_theta_margin"),
            max_track_speed=value("max_track_speed"),
            max_track_acceleration=value("max_track_acceleration"),
            initial_mode=S.MODE_TENSIONED if mode == "tensioned" else S.MODE_RELAXED,
        ).validated(self.robot)

    def _ticks_per_state(self, overrides: dict[str, Any]) -> int:
        """Loop ticks between two front_part/state messages (1: every tick)."""
        def value(name: str) -> float:
            return float(overrides[name] if name in overrides else self.get_parameter(name).value)
        return max(1, round(value("rate_hz") / min(value("state_rate"), value("rate_hz"))))

    def _on_parameters(self, params):
        overrides = {p.name: p.value for p in params}
        try:
            cfg = self._config_from_parameters(overrides)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        with self._lock:
            self.servo.reconfigure(cfg)
        if "rate_hz" in overrides or "state_rate" in overrides:
            self._state_every = self._ticks_per_state(overrides)
        if "rate_hz" in overrides:
            if self._loop is not None:
                self._loop.set_period(cfg.period)
            else:
                self._timer.period = cfg.period
                self._timer_stats.nominal = cfg.period
        return SetParametersResult(successful=True)

    # ----------------------------------------------------------------- inputs
    def _guard(self, callback):
        """A subscription callback that counts and logs its exceptions instead of killing the node."""
        def wrapped(msg) -> None:
            try:
                callback(msg)
            except Exception as exc:  # noqa: BLE001 - bad input must not stop the servo
                self.callback_errors += 1
                self._log_callback_error(f"{callback.__name__}: {exc.__class__.__name__}: {exc}")
        return wrapped

    def _log_callback_error(self, text: str) -> None:
        self.get_logger().error(text, throttle_duration_sec=2.0)

    def _on_command(self, msg) -> None:
        cmd = S.FrontPartInput(mode=int(msg.mode), command_type=int(msg.command_type), theta=float(msg.theta),
                               elongation=float(msg.elongation), theta_rate=float(msg.theta_rate),
                               elongation_rate=float(msg.elongation_rate), source=str(msg.source))
        with self._lock:
            ok = self.servo.command(cmd, self.clock.now())
        if not ok:
            self.get_logger().warning(f"rejected front_part/command from '{msg.source}': mode {msg.mode}, "
                                      f"type {msg.command_type}, theta {msg.theta}, l {msg.elongation}, "
                                      f"rates {msg.theta_rate} {msg.elongation_rate}",
                                      throttle_duration_sec=2.0)

    def _on_twist(self, msg) -> None:
        with self._lock:
            ok = self.servo.velocity(float(msg.linear.x), float(msg.angular.z), self.clock.now())
        if not ok:
            self.get_logger().warning("rejected cmd_vel with non-finite values", throttle_duration_sec=2.0)

    def _on_joints(self, msg) -> None:
        names = list(msg.name)
        try:
            i_t = names.index(self.robot.front.name)
            i_l = names.index(self.robot.elongation.name)
            theta, el = float(msg.position[i_t]), float(msg.position[i_l])
        except (ValueError, IndexError):
            self.unknown_joint_messages += 1
            return
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        now = self.clock.now()
        measured_at = math.nan  # when the encoders were read (the driver's stamp), on the control clock
        if stamp == self._held_stamp[0]:
            # the same reading again (the driver republishes until a board answers): the same
            # time, not a new conversion whose clock-offset jitter would put it out of order
            measured_at = self._held_stamp[1]
        elif stamp > 0.0:
            age = self.get_clock().now().nanoseconds * 1e-9 - stamp
            if abs(age) <= FOREIGN_STAMP_AGE:
                self._ages.append(age)
                if len(self._ages) > 1000:
                    del self._ages[:500]
                measured_at = now - max(0.0, age)
            elif not self.foreign_stamps:
                self.foreign_stamps += 1
                self.get_logger().warning(f"joint_states stamped {age:.0f} s away from this node's clock: another "
                                          "clock (use_sim_time differs?); their stamps are ignored")
            else:
                self.foreign_stamps += 1
        with self._lock:
            finite = math.isfinite(theta) and math.isfinite(el)
            ok = self.servo.feedback(theta, el, now, measured_at)
        if ok:
            self._held_stamp = (stamp, measured_at)
        if not ok:
            self.get_logger().warning("rejected joint_states: " + (
                "older than the sample already held (out of order)" if finite else
                "non-finite front/elongation positions"), throttle_duration_sec=2.0)

    def _on_estop(self, msg) -> None:
        with self._lock:
            was = self.servo.estop
            self.servo.emergency_stop(bool(msg.data))
        if was != bool(msg.data):
            if msg.data:
                self.get_logger().warning("emergency stop ENGAGED: all four motors disabled")
            else:
                self.get_logger().info("emergency stop released")

    # ----------------------------------------------------------------- the loop
    def _on_timer(self) -> None:
        now = self.clock.now()
        if self._timer_last is not None:
            self._timer_stats.record(now - self._timer_last, 0.0)
        self._timer_last = now
        self._tick(now)

    _STATE_FIELDS = ("theta_command", "elongation_command", "theta_setpoint", "elongation_setpoint",
                     "theta_measured", "elongation_measured", "perimeter", "perimeter_setpoint", "perimeter_min",
                     "perimeter_max", "slack", "elongation_band_low", "elongation_band_high")

    def _tick(self, now: float) -> None:
        for msg, _ in self.sub_joints.take_all():
            self._on_joints_guarded(msg)
        stamp = self.get_clock().now().to_msg()
        with self._lock:
            st = self.servo.step(now)
        # the two messages of a tick are built once and refilled (publish serialises at once)
        cmd, state = self._out_cmd, self._out_state
        if [m.name for m in cmd.motors] != [m.name for m in st.motors]:
            cmd.motors = [MotorCommand(name=m.name) for m in st.motors]
        cmd.header.stamp = stamp
        for mc, m in zip(cmd.motors, st.motors):
            mc.mode, mc.setpoint, mc.velocity_limit = m.mode, float(m.setpoint), float(m.velocity_limit)
        self.pub_cmd.publish(cmd)
        self._state_ticks += 1
        key = (st.mode, bool(st.holding), int(st.active_limits), int(st.violations))
        if self._state_ticks >= self._state_every or key != self._state_key:
            self._state_ticks, self._state_key = 0, key
            state.header.stamp = stamp
            state.mode = st.mode
            for field in self._STATE_FIELDS:
                setattr(state, field, float(getattr(st, field)))
            state.active_limits = int(st.active_limits)
            state.holding = bool(st.holding)
            state.hold_reason = st.hold_reason
            state.violations = int(min(st.violations, 2**32 - 1))
            self.pub_state.publish(state)
        self._last_state = st
        if st.hold_reason != self._hold_reason:
            self._hold_reason = st.hold_reason
            kinds = re.sub(r"\s*\([^)]*\)", "", st.hold_reason)  # the reasons without their changing ages
            if kinds != self._hold_logged:
                self._hold_logged = kinds
                if st.hold_reason:
                    self._log_hold(st.hold_reason)
                else:
                    self._log_running()

    def _log_hold(self, reason: str) -> None:
        # One call site per severity: rclpy refuses to change a call site's severity.
        self.get_logger().warning(f"holding: {reason}")

    def _log_running(self) -> None:
        self.get_logger().info("running: commands and joint feedback fresh")

    def loop_stats(self) -> dict[str, float]:
        return self._loop.stats.summary() if self._loop is not None else self._timer_stats.summary()

    def _publish_diagnostics(self) -> None:
        st = self._last_state
        c = self.servo.counters
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        loop = DiagnosticStatus(name="tension_servo: control loop", hardware_id="b2p2")
        stats = self.loop_stats()
        p99 = stats.get("period_error_p99", math.nan)
        loop.level = DiagnosticStatus.OK if not p99 > 0.002 else DiagnosticStatus.WARN
        loop.message = f"{self.servo.config.rate_hz:.0f} Hz, period error p99 {p99 * 1e3:.3f} ms"
        kv = {"loop": self.loop_kind, "rate_hz": self.servo.config.rate_hz,
              "scheduler": self._loop.scheduler if self._loop is not None else "executor timer",
              "executor_scheduler": self.executor_scheduler,
              "loop_errors": self._loop.errors if self._loop is not None else 0,
              **{k: v for k, v in stats.items()}}
        loop.values = [KeyValue(key=k, value=str(v)) for k, v in kv.items()]
        tens = DiagnosticStatus(name="tension_servo: track tension", hardware_id="b2p2")
        if st is None:
            tens.level, tens.message = DiagnosticStatus.STALE, "no tick yet"
        elif st.violations:
            tens.level, tens.message = DiagnosticStatus.ERROR, f"{st.violations} measured perimeters out of range"
        elif st.holding:
            tens.level, tens.message = DiagnosticStatus.WARN, f"holding: {st.hold_reason}"
        else:
            tens.level, tens.message = DiagnosticStatus.OK, "running"
        values: dict[str, Any] = {
            **c, "unknown_joint_messages": self.unknown_joint_messages,
            "callback_errors": self.callback_errors, "foreign_joint_stamps": self.foreign_stamps,
            "last_command_source": self.servo.last_command_source}
        if st is not None:
            values.update(mode="tensioned" if st.mode == S.MODE_TENSIONED else "relaxed",
                          perimeter=st.perimeter, slack=st.slack, theta=st.theta_measured,
                          elongation=st.elongation_measured, active_limits=st.active_limits,
                          hold_reason=st.hold_reason)
        ages = sorted(self._ages[-200:])
        if ages:
            age99 = ages[min(len(ages) - 1, int(0.99 * len(ages)))]
            values["joint_states_age_p99"] = age99
            if age99 > self.servo.config.feedback_latency and tens.level == DiagnosticStatus.OK:
                tens.level = DiagnosticStatus.WARN
                tens.message = (f"joint_states {age99 * 1e3:.1f} ms old (p99) > feedback_latency "
                                f"{self.servo.config.feedback_latency * 1e3:.0f} ms: the guarantee assumes less")
        tens.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr.status = [loop, tens]
        self.pub_diag.publish(arr)

    def final_command(self):
        """The last actuators/command: all four motors MODE_HOLD, or MODE_DISABLED while the
        emergency stop is engaged (shutting down must not re-energise disabled motors)."""
        mode = MotorCommand.MODE_DISABLED if self.servo.estop else MotorCommand.MODE_HOLD
        cmd = ActuatorCommand()
        cmd.header.stamp = self.get_clock().now().to_msg()
        cmd.header.frame_id = "base_link"
        for name in (self.robot.left_track_joint, self.robot.right_track_joint, self.robot.front.name,
                     self.robot.elongation.name):
            cmd.motors.append(MotorCommand(name=name, mode=mode, setpoint=0.0, velocity_limit=0.0))
        return cmd

    def destroy_node(self) -> None:
        self.polled.destroy()
        super().destroy_node()

    def close(self, ack_timeout: float = 1.0) -> None:
        """Stop the loop, then publish the final command (see final_command) and wait up to
        ``ack_timeout`` s for reliable subscribers to acknowledge it. Called by node_runtime
        on SIGINT / SIGTERM while the context is still alive."""
        if self._loop is not None:
            self._loop.stop()
            if self._loop._thread.is_alive():
                self.get_logger().error("control loop thread did not stop within 2 s")
        else:
            self._timer.cancel()
        try:
            cmd = self.final_command()
            self.pub_cmd.publish(cmd)
            acked = self.pub_cmd.wait_for_all_acked(Duration(seconds=ack_timeout))
            mode = "disabled (emergency stop)" if self.servo.estop else "hold"
            self.get_logger().info(f"final actuators/command sent: all four motors {mode}"
                                   + ("" if acked else f" (not acknowledged within {ack_timeout:.1f} s)"))
        except Exception as exc:  # noqa: BLE001 - shutting down: report, do not mask the exit
            self.get_logger().error(f"final actuators/command not sent: {exc.__class__.__name__}: {exc}")


# One executor thread (this one) for the subscriptions; the control loop has its own
# thread. (Measured here: a MultiThreadedExecutor's Python thread pool contends for the
# GIL and made the 100 Hz loop miss deadlines by 10-160 ms under load.) On SIGINT /
# SIGTERM the loop stops and a last command holds all four motors (close()).
main = node_main("tension_servo", __doc__, TensionServoNode, parameters=PARAMETERS, epilog=EPILOG, on_started=_on_started)


if __name__ == "__main__":
    sys.exit(main())
