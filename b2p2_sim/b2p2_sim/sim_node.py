"""The simulator node (helpers of b2p2_sim/nodes/sim.py): ROS shell around b2p2_core.sim.

Threads: the physics loop owns pybullet and runs in the main thread; an executor spins
the node's callbacks in a background thread; callbacks only hand data over under a lock.
All stamps are simulation time (the node is the clock source: it ignores use_sim_time).
/diagnostics is published by the physics loop itself once per wall-clock second
(``diagnostics_period``), so its counters are read without locks and its period does not
depend on the real-time factor.
"""

from __future__ import annotations

import math
import os
import select
import struct
import threading
import time
from typing import Any

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from b2p2_control.parameters import ParameterTable, declare, declare_table, load_table
from b2p2_core.robot import load_robot
from b2p2_core.rostime import split_seconds
from b2p2_core.signal_flag import SignalFlag
from b2p2_core.sim.devices import SimDevices
from b2p2_core.sim.engine import MODE_DISABLED, MODE_HOLD, MODE_POSITION, MODE_VELOCITY, Simulation
from b2p2_core.sim.lockstep import LockstepGate
from b2p2_core.sim.params import load_sim_params
from b2p2_core.sim.sensors import SensorConfig, SimSensors
from b2p2_core.sim.world import load_world
from b2p2_msgs.msg import ActuatorCommand, ClimberState, GroundTruth, TensionEvent, TensionState

PARAMETERS: ParameterTable = load_table("b2p2_sim", "sim")


def stamp(t: float) -> TimeMsg:
    sec, nanosec = split_seconds(t)
    return TimeMsg(sec=sec, nanosec=nanosec)


class SimNode(Node):
    """pybullet B2P2: /clock, ground truth, tension events, serial devices or direct I/O."""

    def __init__(self) -> None:
        super().__init__("b2p2_sim")
        v = declare_table(self, PARAMETERS, read_only=set(PARAMETERS) - {"real_time_factor"})
        self.world_name, physics, mass_model = v["world"], v["physics_config"], v["mass_model"]
        self.rtf, gui, self.direct_io = v["real_time_factor"], v["gui"], v["direct_io"]
        serial, run_dir = v["serial_devices"], v["run_dir"]
        self.gt_period = 1.0 / v["ground_truth_rate"]
        self.js_period = 1.0 / v["joint_states_rate"]
        self.cmd_timeout = v["command_timeout"]
        theta0, noise, seed = v["initial_theta"], v["sensor_noise"], v["seed"]
        self.max_sim_time = v["max_sim_time"]
        self.diag_period = v["diagnostics_period"]
        self.clock_period = 1.0 / v["clock_rate"]
        self.lockstep = v["lockstep"]
        # A participant on a timer of period T ticks at the first /clock past its own grid
        # deadline: up to T + clock period + 2 physics steps behind the simulation, hence the
        # default lags (100 Hz servo: 10 + 10 + 8.3 ms; 20 Hz climber: 50 + 10 + 8.3 ms).
        lock_topics = list(v["lockstep_topics"])
        lock_lags = [float(x) for x in v["lockstep_topic_lags"]]
        self.device_lag, lock_timeout = v["lockstep_device_lag"], v["lockstep_timeout"]
        if len(lock_topics) != len(lock_lags):
            raise ValueError("lockstep_topics and lockstep_topic_lags need the same length")

        if gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            # pybullet's GUI would print "cannot connect to X server" and end the process.
            self.get_logger().error("gui:=true but no DISPLAY: running headless")
            gui = False
        self.robot = load_robot()
        params = load_sim_params(physics or None, mass_model or None)
        self.world = load_world(self.world_name)
        self.sim = Simulation(world=self.world, robot=self.robot, params=params, gui=gui, theta0=theta0)
        self.sensors = SimSensors(self.sim, SensorConfig(noise=noise, seed=seed))
        self.devices: SimDevices | None = None
        if serial:
            self.devices = SimDevices(self.sim, self.sensors, run_dir=run_dir, motor_boards=not self.direct_io)
            for name, path in self.devices.paths().items():
                link = self.devices.links().get(name, "")
                declare(self, f"devices.{name}", link or path, f"path of the simulated {name}", read_only=True)
                self.get_logger().info(f"serial device {name}: {link} -> {path}")
        self.get_logger().info(
            f"world {self.world.name!r}, mass model {params.mass_model.name!r} (chassis CoG offset "
            f"{self.sim.model.chassis_cog_offset} m{', from the robot YAML' if params.mass_model.from_robot else ''}), "
            f"model {self.sim.model.description.name!r} URDF + track model, step {params.time_step:.6f} s, "
            f"{params.solver_iterations} solver iterations, real_time_factor {self.rtf}, direct_io {self.direct_io}")

        self.lock = threading.Lock()
        self._stop = SignalFlag()  # set by a signal handler: no lock (b2p2_core.signal_flag)
        self.pending_cmds: list[ActuatorCommand] = []
        self.rerail_requests: list[threading.Event] = []
        self.last_cmd_time = -math.inf
        self.bad_commands = 0  # motor commands rejected: unknown joint or mode (counted per MotorCommand)
        self.nan_setpoints = 0  # velocity / position set-points not finite: ignored, the last command kept
        self.commands = 0  # ActuatorCommand messages consumed
        self.last_rejection = ""
        self.tension_events = 0
        self.step_overruns = 0  # loop iterations that ended behind the real-time schedule (rtf > 0)
        self.pace_resets = 0  # times the loop fell > 0.5 s behind and gave up catching up
        self._diag_last: tuple[float, float, int, int, int] | None = None  # wall, sim, steps, rejected, nan

        self.clock_pub = self.create_publisher(Clock, "/clock", 10)
        self.gt_pub = self.create_publisher(GroundTruth, "sim/ground_truth", 10)
        ev_qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.ev_pub = self.create_publisher(TensionEvent, "sim/tension_events", ev_qos)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.js_pub = None
        if self.direct_io:
            self.js_pub = self.create_publisher(JointState, "joint_states", 10)
            self.create_subscription(ActuatorCommand, "actuators/command", self._on_cmd, 10)
        self.gate = LockstepGate(lock_timeout)
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._stamps: dict[str, float] = {}  # topic -> newest header.stamp, s (sim)
        self.lockstep_events = 0
        if self.lockstep:
            for topic, lag in zip(lock_topics, lock_lags):
                self.gate.add(topic, lag)
                self.create_subscription(_raw_type(topic), topic, self._stamp_callback(topic), 10, raw=True)
            if self.devices is not None:
                for name in self.devices.boards:
                    self.gate.add(f"motor board {name}", self.device_lag)
                if self.devices.sensor_pty is not None:
                    self.gate.add("sensor board", self.device_lag)
        self.create_service(Trigger, "sim/rerail", self._on_rerail)
        self.create_service(Trigger, "sim/reset", self._on_reset)
        self.reset_requests: list[threading.Event] = []
        self.add_on_set_parameters_callback(self._on_params)

    # ------------------------------------------------------------- callbacks
    def _on_params(self, params: list[Any]) -> Any:
        for prm in params:
            if prm.name == "real_time_factor":
                self.rtf = float(prm.value)
                self._pace_reset = True
        return SetParametersResult(successful=True)

    def _on_cmd(self, msg: ActuatorCommand) -> None:
        with self.lock:
            self.pending_cmds.append(msg)

    def _on_rerail(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        ev = threading.Event()
        with self.lock:
            self.rerail_requests.append(ev)
        if not ev.wait(5.0):
            resp.success, resp.message = False, "simulation loop did not answer"
            return resp
        ok = getattr(ev, "result", False)
        resp.success = bool(ok)
        resp.message = "tracks back on the pulleys" if ok else "perimeter still below L_min: cannot re-rail"
        return resp

    def _on_reset(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        ev = threading.Event()
        with self.lock:
            self.reset_requests.append(ev)
        resp.success = ev.wait(5.0)
        resp.message = "robot back at its start pose" if resp.success else "simulation loop did not answer"
        return resp

    # ----------------------------------------------------------- loop pieces
    def _apply_commands(self) -> None:
        with self.lock:
            cmds, self.pending_cmds = self.pending_cmds, []
            rer, self.rerail_requests = self.rerail_requests, []
            rst, self.reset_requests = self.reset_requests, []
        for ev in rst:
            self.sim.reset_robot()
            self.last_cmd_time = -math.inf
            if self.devices is not None:
                self.devices.resync()
            ev.set()
        self.commands += len(cmds)
        for msg in cmds:
            for m in msg.motors:
                try:
                    if m.mode not in (MODE_DISABLED, MODE_VELOCITY, MODE_POSITION, MODE_HOLD):
                        raise ValueError(f"unknown mode {m.mode}")
                    if m.mode in (MODE_VELOCITY, MODE_POSITION) and not math.isfinite(m.setpoint):
                        if m.name not in self.sim.motors:
                            raise KeyError(f"unknown motor {m.name!r}")
                        self.nan_setpoints += 1  # NaN / inf: ignored, the motor keeps its last command
                        continue
                    self.sim.set_motor(m.name, m.mode, m.setpoint if math.isfinite(m.setpoint) else 0.0,
                                       m.velocity_limit if math.isfinite(m.velocity_limit) else 0.0)
                    self.last_cmd_time = self.sim.time
                except (KeyError, ValueError) as exc:
                    self.bad_commands += 1
                    self.last_rejection = f"{m.name!r}: {exc}"
                    self.get_logger().warn(f"actuators/command rejected ({self.bad_commands} so far): {exc}",
                                           throttle_duration_sec=2.0)
        for ev in rer:
            ev.result = self.sim.tension.rerail()  # type: ignore[attr-defined]
            ev.set()
        if self.direct_io and self.cmd_timeout > 0 and self.sim.time - self.last_cmd_time > self.cmd_timeout:
            r = self.robot
            for name in (r.left_track_joint, r.right_track_joint):
                if self.sim.motors[name].mode == MODE_VELOCITY and self.sim.motors[name].setpoint != 0.0:
                    self.sim.set_motor(name, MODE_VELOCITY, 0.0)

    def publish_joint_states(self) -> None:
        js = self.sim.joint_state()
        msg = JointState()
        msg.header.stamp = stamp(self.sim.time)
        msg.name = list(js.names)
        msg.position, msg.velocity, msg.effort = list(js.position), list(js.velocity), list(js.effort)
        assert self.js_pub is not None
        self.js_pub.publish(msg)

    def publish_ground_truth(self) -> None:
        g = self.sim.ground_truth()
        m = GroundTruth()
        m.header.stamp = stamp(g.time)
        m.header.frame_id = "odom"
        m.pose.position.x, m.pose.position.y, m.pose.position.z = g.position
        m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = g.orientation
        m.twist.linear.x, m.twist.linear.y, m.twist.linear.z = g.linear_velocity
        m.twist.angular.x, m.twist.angular.y, m.twist.angular.z = g.angular_velocity
        m.centre_of_gravity = Point(x=g.cog[0], y=g.cog[1], z=g.cog[2])
        m.zmp = Point(x=g.zmp[0], y=g.zmp[1], z=g.zmp[2])
        m.contacts = [Point(x=c[0], y=c[1], z=c[2]) for c in g.contacts]
        m.stability_margin = g.stability_margin if math.isfinite(g.stability_margin) else -1.0e9
        m.track_perimeter = g.perimeter
        m.tipped_over = g.tipped_over
        m.steps_climbed = g.steps_climbed
        m.steps_descended = g.steps_descended
        self.gt_pub.publish(m)

    def publish_events(self) -> None:
        evs, self.sim.pending_events = self.sim.pending_events, []
        self.tension_events += len(evs)
        for e in evs:
            m = TensionEvent()
            m.header.stamp = stamp(e.time)
            m.header.frame_id = "base_link"
            m.kind = int(e.kind)
            m.perimeter, m.perimeter_min, m.perimeter_max = e.perimeter, e.perimeter_min, e.perimeter_max
            m.theta, m.elongation = e.theta, e.elongation
            self.ev_pub.publish(m)
            self.get_logger().warn(f"track tension event {e.kind.name}: perimeter {e.perimeter:.4f} m "
                                   f"(band [{e.perimeter_min:.4f}, {e.perimeter_max:.4f}]) "
                                   f"at θ={e.theta:.3f} l={e.elongation:.3f}")

    def publish_diagnostics(self, wall: float) -> None:
        """One DiagnosticStatus "b2p2_sim: simulation" (hardware_id "b2p2").

        Level ERROR while the robot is tipped over (latched) or a track is derailed, else
        WARN when motor commands were rejected or NaN set-points ignored since the last
        message, or when the loop achieved < 80 % of a non-zero real_time_factor; else OK.
        """
        sim = self.sim
        steps, rejected, nan = sim.steps, self.bad_commands, self.nan_setpoints
        last = self._diag_last or (wall, sim.time, steps, rejected, nan)
        self._diag_last = (wall, sim.time, steps, rejected, nan)
        d_wall, d_sim = wall - last[0], sim.time - last[1]
        rtf = d_sim / d_wall if d_wall > 0 else math.nan
        new_rej, new_nan = rejected - last[3], nan - last[4]
        tipped, derailed = bool(sim.gt.tipped), bool(sim.tension.derailed)
        st = DiagnosticStatus(name="b2p2_sim: simulation", hardware_id="b2p2")
        if tipped or derailed:
            st.level = DiagnosticStatus.ERROR
            st.message = " and ".join(t for t, on in (("tipped over", tipped), ("track derailed", derailed)) if on)
        elif new_rej or new_nan:
            st.level = DiagnosticStatus.WARN
            st.message = f"{new_rej} motor commands rejected, {new_nan} NaN set-points ignored in the last {d_wall:.1f} s"
        elif any(part.lost for part in self.gate.participants.values()):
            st.level = DiagnosticStatus.WARN
            st.message = "lockstep: not waiting for " + ", ".join(
                part.name for part in self.gate.participants.values() if part.lost) + " (no progress: lost)"
        elif self.rtf > 0 and rtf < 0.8 * self.rtf:
            st.level = DiagnosticStatus.WARN
            st.message = f"behind real time: achieved real-time factor {rtf:.2f} < target {self.rtf:g}"
        else:
            st.level = DiagnosticStatus.OK
            st.message = f"running, real-time factor {rtf:.2f}"
        values = {
            "world": self.world.name, "sim_time": f"{sim.time:.3f}", "physics_steps": steps,
            "physics_steps_per_s": f"{(steps - last[2]) / d_wall:.0f}" if d_wall > 0 else "nan",
            "real_time_factor_target": self.rtf, "real_time_factor_achieved": f"{rtf:.3f}",
            "step_overruns": self.step_overruns, "pace_resets": self.pace_resets,
            "actuator_commands": self.commands, "rejected_commands": rejected,
            "nan_setpoints_ignored": nan, "last_rejection": self.last_rejection,
            "tension_events": self.tension_events, "derailed": derailed, "tipped_over": tipped,
            "direct_io": self.direct_io, "lockstep": self.lockstep,
            "lockstep_held_wall_s": f"{self.gate.held_total(wall):.3f}"}
        for part in self.gate.participants.values():
            lag = sim.time - part.progress if part.active else math.nan
            values[f"lockstep {part.name}"] = (
                ("lost" if part.lost else "active" if part.active else "not seen") +
                f", lag {lag * 1e3:.1f} ms, held {part.holds} times / {part.held_for:.2f} s, lost {part.losses} times")
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = stamp(sim.time)
        self.diag_pub.publish(arr)

    def _stamp_callback(self, topic: str):
        def on_message(data: bytes) -> None:
            t = _header_stamp(data)
            if t is None:
                return
            with self.lock:
                if t > self._stamps.get(topic, -math.inf):
                    self._stamps[topic] = t
            try:
                os.write(self._wake_w, b"x")  # wake the physics loop if it is holding
            except BlockingIOError:
                pass
        return on_message

    def _report_progress(self, wall: float) -> None:
        """Feed the gate: stamps seen on the lockstep topics, serial commands, sensor reads."""
        gate = self.gate
        with self.lock:
            stamps = dict(self._stamps)
        for topic, t in stamps.items():
            if gate.report(topic, t, wall):
                self.get_logger().info(f"lockstep: {topic} publisher back")
        if self.devices is not None:
            for name, t in self.devices.last_command_time.items():
                if gate.report(f"motor board {name}", t, wall):
                    self.get_logger().info(f"lockstep: motor board {name} driver back")
            if self.devices.sensor_pty is not None and self.devices.stats.sensor_frames \
                    and self.devices.sensor_backlog() == 0:
                if gate.report("sensor board", self.sim.time, wall):
                    self.get_logger().info("lockstep: sensor board driver back")

    def _hold_until_caught_up(self, next_time: float) -> None:
        """Lockstep: serve the serial devices and wait while a participant lags (see the gate)."""
        logged = None
        while not self._stop.is_set():
            wall = time.monotonic()
            self._report_progress(wall)
            holder, lost = self.gate.holder(next_time, wall)
            for p in lost:
                self.lockstep_events += 1
                self.get_logger().warning(
                    f"lockstep: {p.name} made no progress for {self.gate.timeout:.1f} s (wall): declared lost, "
                    f"simulated time goes on without it (its consumers' watchdogs will act)")
            if holder is None:
                return
            if logged is None:
                logged = holder.name
            if self.devices is not None:
                for fd in self.devices.wait_for_boards(0.005, [self._wake_r]):
                    _drain(fd)
                self.devices.serve_boards()
                self._apply_commands()
            else:
                _wait_readable(self._wake_r, 0.005)
            now = time.monotonic()
            if now >= self._next_diag:
                self._next_diag = max(self._next_diag + self.diag_period, now)
                self.publish_diagnostics(now)

    def stop(self) -> None:
        """Ask the physics loop to end (from a signal handler or another thread)."""
        self._stop.set()
        try:
            os.write(self._wake_w, b"x")
        except (BlockingIOError, OSError):
            pass

    def run(self) -> None:
        """The physics loop (main thread) until :meth:`stop` or the context's shutdown."""
        sim = self.sim
        dt = sim.params.time_step
        next_gt = 0.0
        next_js = 0.0
        next_clock = 0.0
        self._pace_reset = True
        wall0 = sim0 = 0.0
        self._next_diag = time.monotonic()
        while not self._stop.is_set() and rclpy.ok(context=self.context):
            if self._pace_reset:
                wall0, sim0 = time.monotonic(), sim.time
                self._pace_reset = False
            if self.lockstep:
                self._hold_until_caught_up(sim.time + dt)
                if self._stop.is_set():
                    break
            self._apply_commands()
            sim.step(1)
            if self.devices is not None:
                self.devices.poll()
            if sim.time + 1e-9 >= next_clock:
                next_clock = max(next_clock + self.clock_period, sim.time)
                self.clock_pub.publish(Clock(clock=stamp(sim.time)))
            if sim.pending_events:
                self.publish_events()
            if sim.time + 1e-9 >= next_gt:
                next_gt = max(next_gt + self.gt_period, sim.time)
                self.publish_ground_truth()
            if self.js_pub is not None and sim.time + 1e-9 >= next_js:
                next_js = max(next_js + self.js_period, sim.time)
                self.publish_joint_states()
            if self.max_sim_time > 0 and sim.time >= self.max_sim_time:
                self.get_logger().info(f"max_sim_time {self.max_sim_time} s reached")
                break
            now = time.monotonic()
            if now >= self._next_diag:
                self._next_diag = max(self._next_diag + self.diag_period, now)
                self.publish_diagnostics(now)
            if self.rtf > 0:
                ahead = (sim.time - sim0) / self.rtf - (now - wall0)
                if ahead > 0:
                    self._stop.wait(min(ahead, 0.1))
                else:
                    self.step_overruns += 1
                    if ahead < -0.5:  # cannot keep up: do not try to catch up forever
                        wall0, sim0 = time.monotonic(), sim.time
                        self.pace_resets += 1
            elif sim.steps % 64 == 0:
                time.sleep(0)  # let the executor thread take the GIL

    def close(self) -> None:
        """Release the devices and the physics client (after the executor has stopped)."""
        if self.devices is not None:
            self.devices.close()
        self.sim.close()
        self._stop.close()
        fds, self._wake_r, self._wake_w = (self._wake_r, self._wake_w), -1, -1  # a late stop() writes nowhere
        for fd in fds:
            try:
                os.close(fd)
            except OSError:
                pass


_STAMPED_TYPES = {"actuators/command": ActuatorCommand, "stair_climber/state": ClimberState,
                  "front_part/state": TensionState}


def _raw_type(topic: str) -> Any:
    """Message type of a lockstep topic (the raw subscription still needs it)."""
    try:
        return _STAMPED_TYPES[topic.lstrip("/")]
    except KeyError:
        raise ValueError(f"lockstep topic {topic!r}: known are {', '.join(_STAMPED_TYPES)}") from None


def _header_stamp(data: bytes) -> float | None:
    """header.stamp (s) of a serialized message whose first field is a std_msgs/Header."""
    if len(data) < 12 or data[1] not in (0, 1):
        return None
    sec, nsec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
    return sec + nsec * 1e-9


def _drain(fd: int) -> None:
    try:
        while os.read(fd, 4096):
            pass
    except (BlockingIOError, OSError):
        pass


def _wait_readable(fd: int, timeout: float) -> None:
    try:
        if select.select([fd], [], [], timeout)[0]:
            _drain(fd)
    except (OSError, ValueError):
        pass
