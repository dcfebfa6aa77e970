"""`ros2 run b2p2_control motor_driver`: actuators/command -> AT commands -> joint_states.

One RS232 port per motor power board (protocol: doc/serial_protocols.md), all served by one
thread at `rate` Hz, every board's cycle at the same time (b2p2_core.protocols.motor_bus;
a slow board delays only its own cycle). A board's cycle (b2p2_core.protocols.motor_link)
turns the latest b2p2_msgs/ActuatorCommand set-point of its joint into AT+VEL / AT+POS / AT+HOLD / AT+EN,
reads the encoder from the reply, retries on timeouts, reconnects when the port
vanishes and returns, and re-initialises the board (ATI identity check, AT+WDT
watchdog, AT+CLR). Publishes:
  joint_states  sensor_msgs/JointState at `rate` (on the robot, as soon as the period's
      replies are in): left/right_track_joint (rad, rad/s of the drive pulley), front_joint
      (rad), elongation_joint (m); only joints with fresh feedback
  motors/status  b2p2_msgs/MotorBoardStatus at `status_rate`
  /diagnostics  one status per board every `diagnostics_period` (1 s, as diagnostic_updater)
Position set-points beyond the joint limits of b2p2.yaml (front_joint, elongation_joint) are
clamped (counted: clamped_commands in /diagnostics); NaN/Inf or unknown joints are rejected
(rejected_commands). No command yet: motors disabled. Commands older than `command_timeout`: tracks at zero
velocity, the two joints hold (the board watchdog backs this up if the driver dies).
Timing: with use_sim_time the board cycles run once per `rate` period of simulated time and
command_timeout / feedback_timeout are simulated seconds (the simulator holds time while the
driver lags); on the robot they are wall-clock (monotonic) as the boards' own watchdog.
Serial reply timeouts are always wall-clock: they measure the link. On the robot the board
thread asks for SCHED_FIFO (`realtime_priority`) and logs one line if the OS refuses; in
simulation it does not (simulated time waits for it).
"""

from __future__ import annotations

import math
import sys
import threading
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState

from b2p2_control.control_clock import ControlClock, create_periodic
from b2p2_control.drivers_common import diag_status
from b2p2_control.node_runtime import node_main
from b2p2_control.parameters import ParameterTable, declare, declare_table, load_table
from b2p2_control.polled_inputs import PolledInputs
from b2p2_control.precise_loop import try_realtime
from b2p2_core.protocols import motor_board as mb
from b2p2_core.protocols.motor_bus import MotorBus
from b2p2_core.protocols.motor_link import JointCommand, MotorChannel
from b2p2_core.robot import load_robot
from b2p2_msgs.msg import ActuatorCommand, MotorBoardStatus, MotorCommand, MotorStatus

PARAMETERS: ParameterTable = load_table("b2p2_control", "motor_driver")


class MotorDriver(Node):
    def __init__(self) -> None:
        super().__init__("motor_driver")
        robot = load_robot()
        self.radius = robot.pulley_radius
        names = [robot.left_track_joint, robot.right_track_joint, robot.front.name, robot.elongation.name]
        # from the robot description: declared alone; the fixed ones from PARAMETERS
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self.joint_names = list(p("joint_names", names, "joints, in the order of `ports`", read_only=True))
        ports = list(p("ports", [f"/dev/b2p2_motor_{n}" for n in ("left", "right", "front", "elongation")],
                       "serial device (or symlink) of each board, in the order of joint_names", read_only=True))
        cpu = list(p("counts_per_unit", [mb.DEFAULT_COUNTS_PER_UNIT.get(n, 1000.0) for n in self.joint_names],
                     "encoder counts per SI unit (m of belt, rad, m) of each joint", read_only=True))
        v = declare_table(self, PARAMETERS)
        baud, self.rate, timeout, retries, wdt = (v["baud_rate"], v["rate"], v["reply_timeout"], v["retries"],
                                                  v["board_watchdog_ms"])
        self.command_timeout, self.status_rate, diagnostics_period = (v["command_timeout"], v["status_rate"],
                                                                      v["diagnostics_period"])
        self.feedback_timeout, reconnect, check_id = v["feedback_timeout"], v["reconnect_period"], v["check_identity"]
        lost_after, self.rt_priority = v["lost_after"], v["realtime_priority"]
        self.clock = ControlClock(self)
        if not (len(self.joint_names) == len(ports) == len(cpu)):
            raise ValueError("joint_names, ports and counts_per_unit need the same length")
        self.track_joints = {robot.left_track_joint, robot.right_track_joint}
        # position set-points are clamped to the joint limits of b2p2_description/config/b2p2.yaml
        self.position_limits = {j.name: (j.lower, j.upper) for j in (robot.front, robot.elongation)}
        self.channels = [MotorChannel(n, port, float(k), baud, timeout, retries, wdt, 1.0 / self.status_rate,
                                      reconnect, check_id, lost_after=lost_after)
                         for n, port, k in zip(self.joint_names, ports, cpu)]
        self.commands: dict[str, tuple[JointCommand, float]] = {}
        self.ever_commanded = False
        self.stale_warned = False
        self.rejected_commands = 0
        self.clamped_commands = 0
        # taken by the boards' thread when cycles start (b2p2_control.polled_inputs), not by callbacks
        self.polled = PolledInputs(self)
        self.sub_command = self.polled.topic(ActuatorCommand, "actuators/command", 10, self.clock.now)
        self.pub_js = self.create_publisher(JointState, "joint_states", 10)
        self.pub_status = self.create_publisher(MotorBoardStatus, "motors/status", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._stop = threading.Event()
        self._triggered = threading.Event()   # simulated time: a period began
        self.fb_time: dict[str, float] = {}   # control-clock time of each board's newest feedback, s
        self._fb_stamp = {c.name: 0.0 for c in self.channels}  # the board's feedback stamp last seen
        self._connected = {c.name: False for c in self.channels}
        self._recoveries = {c.name: 0 for c in self.channels}
        self._stamp_of: tuple[float, Time] | None = None  # (oldest reading, its stamp) last published
        self.scheduler = "not started"
        self.bus = MotorBus(self.channels, time.monotonic, self._on_cycle_end)
        self.thread = threading.Thread(target=self._serve, name="motor_boards", daemon=True)
        self.thread.start()
        # On the robot the boards' thread publishes joint_states after each period's cycles;
        # in simulated time one period is: joint_states from the boards' latest feedback,
        # then one cycle of every board (the simulator's lockstep waits for both)
        self._period_timer = create_periodic(self, 1.0 / self.rate, self._on_period) if self.clock.simulated \
            else None
        self._status_timer = create_periodic(self, 1.0 / self.status_rate, self._publish_status)
        self._diag_timer = create_periodic(self, diagnostics_period, self._publish_diagnostics)
        self.get_logger().info("motor boards: " + ", ".join(f"{c.name}@{c.link.port}" for c in self.channels))

    # -- commands --------------------------------------------------------------
    def _take_commands(self) -> None:
        """Apply every actuators/command that came since the last take (the boards' thread)."""
        for msg, now in self.sub_command.take_all():
            for m in msg.motors:
                if m.name not in self.joint_names or m.mode > MotorCommand.MODE_HOLD or \
                        not math.isfinite(m.setpoint) or not math.isfinite(m.velocity_limit):
                    self.rejected_commands += 1
                    self.get_logger().warning(f"actuators/command: rejected {m.name!r} mode {m.mode} "
                                              f"setpoint {m.setpoint}", throttle_duration_sec=2.0)
                    continue
                sp = float(m.setpoint)
                lim = self.position_limits.get(m.name)
                if m.mode == MotorCommand.MODE_POSITION and lim is not None and not lim[0] <= sp <= lim[1]:
                    sp = min(max(sp, lim[0]), lim[1])
                    self.clamped_commands += 1
                    self.get_logger().warning(f"actuators/command: {m.name} position {m.setpoint:.4g} beyond the "
                                              f"joint limits [{lim[0]:.4g}, {lim[1]:.4g}]: clamped to {sp:.4g}",
                                              throttle_duration_sec=2.0)
                self.commands[m.name] = (JointCommand(int(m.mode), sp, float(m.velocity_limit)), now)
                self.ever_commanded = True

    def _command_for(self, name: str, now: float) -> JointCommand:
        entry = self.commands.get(name)
        if entry is None:
            return JointCommand(mb.MODE_DISABLED)
        cmd, t = entry
        if now - t > self.command_timeout:
            if cmd.mode == mb.MODE_DISABLED:
                return cmd
            if not self.stale_warned:
                self.stale_warned = True
                self.get_logger().warning(f"no actuators/command for {self.command_timeout:.2f} s: "
                                          "tracks stopped, joints holding")
            return JointCommand(mb.MODE_VELOCITY, 0.0) if name in self.track_joints else JointCommand(mb.MODE_HOLD)
        self.stale_warned = False
        return cmd

    def _on_period(self) -> None:
        self._publish_joints()
        self._triggered.set()
        self.bus.wake()

    def _start_cycles(self, due: set[int]) -> list[int]:
        """Start a cycle of every board of ``due`` whose previous one has ended (removed from
        ``due``); their indexes."""
        self._take_commands()
        now = self.clock.now()
        started = [i for i in sorted(due) if self.bus.idle(i)]
        for i in started:
            due.discard(i)
            self.bus.start(i, self._command_for(self.channels[i].name, now))
        return started

    def _on_cycle_end(self, i: int) -> None:
        ch = self.channels[i]
        fb = ch.fb
        if fb.stamp != self._fb_stamp[ch.name]:
            self._fb_stamp[ch.name] = fb.stamp
            self.fb_time[ch.name] = self.clock.now()
        if fb.connected != self._connected[ch.name]:
            self._connected[ch.name] = fb.connected
            if fb.connected:
                self.get_logger().info(f"{ch.name}: board on {ch.link.port} answering")
            else:
                self.get_logger().warning(f"{ch.name}: board on {ch.link.port} lost: {fb.last_error}")
        if ch.watchdog_recoveries != self._recoveries[ch.name]:
            self._recoveries[ch.name] = n = ch.watchdog_recoveries
            self.get_logger().warning(
                f"{ch.name}: the board's command watchdog had fired (no command for over "
                f"{ch.board_watchdog_ms} ms: it held the motor); fault cleared, commands resumed ({n} so far)")

    def _serve(self) -> None:
        """The boards' thread (b2p2_core.protocols.motor_bus: every board's cycle at once)."""
        # Simulated time waits for this driver (lockstep), so real-time scheduling would buy
        # nothing there, and SCHED_FIFO threads preempting the GIL holder cost CPU.
        self.scheduler = try_realtime(0 if self.clock.simulated else self.rt_priority)
        if self.rt_priority > 0 and not self.clock.simulated and not self.scheduler.startswith("SCHED_FIFO"):
            self.get_logger().warning(f"board thread: real-time scheduling refused, running {self.scheduler} "
                                      "(grant CAP_SYS_NICE or an rtprio limit for SCHED_FIFO)")
        period = 1.0 / self.rate
        next_t = time.monotonic()
        every = set(range(len(self.channels)))
        due: set[int] = set()
        while not self._stop.is_set():
            if self.clock.simulated:
                # one cycle per period of simulated time: a board still in its previous cycle
                # when the period begins starts the new one as soon as that one ends (the
                # simulator's lockstep waits for every board's exchange of the period)
                if self._triggered.is_set():
                    self._triggered.clear()
                    due |= every
                self._start_cycles(due)
                self.bus.serve(time.monotonic() + 0.1, done=sorted(due))
                continue
            started = self._start_cycles(set(every))
            self.bus.serve(next_t + period, done=started)
            self._publish_joints()
            next_t += period
            if next_t < time.monotonic() - period:  # overran by a period: resynchronise, no burst
                next_t = time.monotonic()
            self.bus.serve(next_t)  # a slow board's cycle goes on; otherwise waits

    # -- publishing --------------------------------------------------------------
    def _publish_joints(self) -> None:
        now = self.clock.now()
        ros_now = self.get_clock().now()  # read with ``now``: the two clocks' offset, before any lock
        js = JointState()
        oldest = now
        for ch in self.channels:
            fb = ch.snapshot()
            taken = self.fb_time.get(ch.name, -math.inf)
            if not fb.connected or now - taken > self.feedback_timeout or not math.isfinite(fb.position):
                continue
            oldest = min(oldest, taken)
            k = 1.0 / self.radius if ch.name in self.track_joints else 1.0
            js.name.append(ch.name)
            js.position.append(fb.position * k)
            js.velocity.append(fb.velocity * k)
        if js.name:
            # Stamped when the oldest of these encoder readings was taken (ROS clock). A reading
            # published again (no board answered since) keeps its stamp: converted anew, the
            # jitter of the clocks' offset could stamp it earlier than the last message.
            if self._stamp_of is None or self._stamp_of[0] != oldest:
                self._stamp_of = (oldest, (ros_now - Duration(seconds=now - oldest)).to_msg())
            js.header.stamp = self._stamp_of[1]
            self.pub_js.publish(js)

    def _publish_status(self) -> None:
        st = MotorBoardStatus()
        st.header.stamp = self.get_clock().now().to_msg()
        st.port = ",".join(c.link.port for c in self.channels)
        for ch in self.channels:
            fb = ch.snapshot()
            s = ch.client.stats
            st.motors.append(MotorStatus(name=ch.name, enabled=fb.enabled, mode=fb.mode, faults=fb.faults,
                                         position=float(fb.position), velocity=float(fb.velocity),
                                         current=float(fb.current), temperature=float(fb.temperature),
                                         timeouts=s.timeouts, retries=s.retries,
                                         errors=s.errors + ch.board_errors + ch.malformed_replies))
        st.connected = all(c.fb.connected for c in self.channels)
        self.pub_status.publish(st)

    def _publish_diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        for ch in self.channels:
            fb = ch.snapshot()
            s = ch.client.stats
            faults = [n for b, n in mb.FAULT_NAMES.items() if fb.faults & b]
            if not fb.connected:
                level, msg = DiagnosticStatus.ERROR, f"not answering: {fb.last_error or ch.link.last_error}"
            elif faults:
                level, msg = DiagnosticStatus.ERROR, "faults: " + ",".join(faults)
            elif fb.last_error:
                level, msg = DiagnosticStatus.WARN, fb.last_error
            else:
                level, msg = DiagnosticStatus.OK, "ok"
            arr.status.append(diag_status(f"{self.get_name()}: {ch.name}", ch.link.port, level, msg, {
                "connected": fb.connected, "enabled": fb.enabled, "mode": fb.mode, "faults": hex(fb.faults),
                "position": fb.position, "velocity": fb.velocity, "commands": s.commands, "timeouts": s.timeouts,
                "retries": s.retries, "errors": s.errors, "stale_replies": s.stale, "board_errors": ch.board_errors,
                "recovered_replies": s.recovered, "overlong_lines": s.overlong,
                "malformed_replies": ch.malformed_replies, "internal_errors": ch.internal_errors,
                "watchdog_recoveries": ch.watchdog_recoveries,
                "reconnects": ch.link.reconnects, "rejected_commands": self.rejected_commands,
                "clamped_commands": self.clamped_commands, "clock": self.clock.describe(),
                "scheduler": self.scheduler}))
        self.pub_diag.publish(arr)

    def close(self) -> None:
        self._stop.set()
        self.bus.wake()
        self.thread.join(timeout=2.0)
        if not self.thread.is_alive():
            self.bus.close()
        for c in self.channels:
            c.close()

    def destroy_node(self) -> None:
        self.polled.destroy()
        super().destroy_node()


main = node_main("motor_driver", __doc__, MotorDriver, parameters=PARAMETERS)


if __name__ == "__main__":
    sys.exit(main())
