"""`ros2 run b2p2_control sensor_board_driver`: the sensor board's serial stream -> ROS.

Reads the one serial stream of the sensor board (protocol: doc/serial_protocols.md) on a
thread, decodes it (b2p2_core.protocols.sensor_board), converts it (b2p2_core.sensors)
and publishes:
  ir/front_0..3, ir/lateral_left, ir/lateral_right  sensor_msgs/Range (REP 117: -Inf too
      close, +Inf nothing in range, NaN invalid; `variance` m^2), on each fresh IR sample
  ir/distance      sensor_msgs/Range: fused distance nose -> step (NaN when invalid)
  imu/chassis, imu/front   sensor_msgs/Imu, orientation only (REP 145: angular velocity and
      linear acceleration covariance[0] = -1, yaw variance `yaw_variance`), the newest frame's
      at `imu_rate` (25 Hz by default, the SHARPs' refresh; 0 = every frame)
  sensor_board/joint_states  sensor_msgs/JointState `ir_support_joint`: the stabilised IR
      support servo's angle (rad), with each fresh IR sample (none while the board reports it
      unknown)
  sensor_board/status  b2p2_msgs/SensorBoardStatus and /diagnostics, at `status_rate`.
Reconnects when the device vanishes and returns (also when `port` is a symlink that is
re-pointed). Subscribes to joint_states for the elongation l (nose offset).
Timing: frame_timeout and the frame rate are measured on the control clock (simulated time
with use_sim_time, else monotonic); on the robot the reader thread asks for SCHED_FIFO
(`realtime_priority`) and logs one line if the OS refuses (in simulation it does not).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections import deque
from pathlib import Path

import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState, Range

from b2p2_control.control_clock import ControlClock, create_periodic
from b2p2_control.drivers_common import diag_status
from b2p2_control.node_runtime import node_main
from b2p2_control.parameters import ParameterTable, declare_table, load_table
from b2p2_control.polled_inputs import PolledInputs
from b2p2_control.precise_loop import try_realtime
from b2p2_core.protocols import sensor_board as sb
from b2p2_core.protocols.serial_link import SerialLink
from b2p2_core.robot import load_robot
from b2p2_core.sensors.board import FRONT_NAMES, LATERAL_NAMES, BoardReadings, SensorBoardConverter
from b2p2_core.sensors.inclinometer import quaternion_from_rpy
from b2p2_msgs.msg import SensorBoardStatus

PARAMETERS: ParameterTable = load_table("b2p2_control", "sensor_board_driver")


class SensorBoardDriver(Node):
    def __init__(self) -> None:
        super().__init__("sensor_board_driver")
        v = declare_table(self, PARAMETERS)
        self.port, self.baud, self.reconnect_period = v["port"], v["baud_rate"], v["reconnect_period"]
        self.frame_timeout, self.max_buffer, self.status_rate = v["frame_timeout"], v["max_buffer"], v["status_rate"]
        front_models, lateral_models, cal_file = v["front_models"], v["lateral_models"], v["calibration_file"]
        window, outlier = v["filter_window"], v["outlier_threshold"]
        c_off, c_sen, c_cross = v["chassis_offset"], v["chassis_sensitivity"], v["chassis_cross_axis"]
        f_off, f_sen, noise = v["front_offset"], v["front_sensitivity"], v["inclinometer_noise_counts"]
        self.yaw_variance, self.distance_reference = v["yaw_variance"], v["distance_reference"]
        self.imu_rate, self.default_elongation = v["imu_rate"], v["default_elongation"]
        self.frames = {"front": v["front_frame"], "lateral_left": v["lateral_left_frame"],
                       "lateral_right": v["lateral_right_frame"], "chassis": v["chassis_imu_frame"],
                       "front_imu": v["front_imu_frame"]}
        if self.distance_reference not in ("nose", "sensor"):
            raise ValueError("distance_reference must be 'nose' or 'sensor'")

        calibration: dict = {}
        if cal_file:
            calibration = dict(yaml.safe_load(Path(cal_file).read_text()) or {})
        calibration.setdefault("chassis_inclinometer", {"offset": list(c_off), "sensitivity": list(c_sen),
                                                        "cross_axis": list(c_cross), "noise_counts": noise})
        calibration.setdefault("front_inclinometer", {"offset": f_off, "sensitivity": f_sen, "noise_counts": noise})
        self.conv = SensorBoardConverter.from_config({
            "front_models": list(front_models), "lateral_models": list(lateral_models), "calibration": calibration,
            "filter_window": window, "outlier_threshold": outlier})
        robot = load_robot()
        self.geometry = {"axle_2_3_min": robot.axle_2_3_min, "pulley_radius": robot.pulley_radius,
                         "axle_1_2": robot.axle_1_2,
                         "support_x": float(robot.sensors.get("ir_support", {}).get("xyz", [robot.axle_1_2])[0])}
        self.elongation_joint = robot.elongation.name
        self.elongation = float(self.default_elongation)

        qos = qos_profile_sensor_data
        self.pub_front = [self.create_publisher(Range, f"ir/{n}", qos) for n in FRONT_NAMES]
        self.pub_lat = [self.create_publisher(Range, f"ir/{n}", qos) for n in LATERAL_NAMES]
        self.pub_dist = self.create_publisher(Range, "ir/distance", qos)
        self.pub_imu_c = self.create_publisher(Imu, "imu/chassis", qos)
        self.pub_imu_f = self.create_publisher(Imu, "imu/front", qos)
        self.servo_joint = v["servo_joint"]
        self.pub_servo = self.create_publisher(JointState, "sensor_board/joint_states", 10)
        self.pub_status = self.create_publisher(SensorBoardStatus, "sensor_board/status", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._build_messages()
        # read at each frame (the elongation places the nose): the newest, decoded when needed
        self.polled = PolledInputs(self)
        self.joint_states = self.polled.topic(JointState, "joint_states", 10, time.monotonic)

        self.rt_priority = v["realtime_priority"]
        self.clock = ControlClock(self)
        self.scheduler = "not started"
        self.decoder = sb.FrameDecoder(self.max_buffer)
        self.link = SerialLink(self.port, self.baud, read_timeout=0.02, reconnect_period=self.reconnect_period)
        self.lock = threading.Lock()
        self.frame_times: deque[float] = deque(maxlen=1000)
        self.last_frame = -math.inf
        self.last_flags = 0
        self.last_servo = math.nan
        # a frame at most this much early still publishes the inclinometers (board clock jitter)
        self._imu_spacing = 0.9 / self.imu_rate if self.imu_rate > 0 else 0.0
        self._imu_due = -math.inf  # control-clock time of the next inclinometer publication
        self.warned_missing = False
        self.publish_errors = 0
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._reader, name="sensor_board_reader", daemon=True)
        self.thread.start()
        self._status_timer = create_periodic(self, 1.0 / self.status_rate, self._publish_status)
        self.get_logger().info(f"sensor board on {self.port} at {self.baud} baud")

    # -- serial thread -------------------------------------------------------------
    def _reader(self) -> None:
        # in simulation, time waits for this driver: no real-time scheduling (see motor_driver)
        self.scheduler = try_realtime(0 if self.clock.simulated else self.rt_priority)
        if self.rt_priority > 0 and not self.clock.simulated and not self.scheduler.startswith("SCHED_FIFO"):
            self.get_logger().warning(f"reader thread: real-time scheduling refused, running {self.scheduler} "
                                      "(grant CAP_SYS_NICE or an rtprio limit for SCHED_FIFO)")
        while not self._stop.is_set():
            if not self.link.connected:
                was = self.link.opens
                if not self.link.ensure_open():
                    if not self.warned_missing:
                        self.get_logger().warning(f"sensor board: cannot open {self.port} ({self.link.last_error}); "
                                                  f"retrying every {self.reconnect_period:.2f} s")
                        self.warned_missing = True
                    self._stop.wait(min(0.05, self.reconnect_period))
                    continue
                with self.lock:
                    self.decoder.reset()
                self.conv.reset_filters()
                self.warned_missing = False
                self.get_logger().info(f"sensor board: {self.port} open" + (" (reconnected)" if was else ""))
            if self.link.target_changed():
                self.link.close("device path changed")
                self.get_logger().warning(f"sensor board: {self.port} now points elsewhere; reopening")
                continue
            data = self.link.read(4096)
            if not self.link.connected:
                self.get_logger().warning(f"sensor board: lost {self.port}: {self.link.last_error}")
                continue
            if not data:
                continue
            with self.lock:
                frames = self.decoder.feed(data)
            for f in frames:
                try:
                    self._publish_frame(f)
                except Exception as exc:  # noqa: BLE001 - never kill the reader thread
                    self.publish_errors += 1
                    self.get_logger().error(f"sensor board: frame {f.seq} not published: {exc}",
                                            throttle_duration_sec=5.0)

    def _update_elongation(self) -> None:
        got = self.joint_states.take_newest()
        if got is None:
            return
        msg = got[0]
        try:
            i = list(msg.name).index(self.elongation_joint)
            v = float(msg.position[i])
            if math.isfinite(v):
                self.elongation = v
        except (ValueError, IndexError):
            pass

    # -- publishing ----------------------------------------------------------------
    def _build_messages(self) -> None:
        """The messages of a frame, built once: each frame updates their changing fields
        (``publish`` serialises at once, so a message can be published again)."""
        def rng(frame_id: str, fov: float, lo: float, hi: float) -> Range:
            m = Range(radiation_type=Range.INFRARED, field_of_view=float(fov), min_range=float(lo), max_range=float(hi))
            m.header.frame_id = frame_id
            return m

        self.msg_front = [rng(self.frames["front"], c.field_of_view, c.min_range, c.max_range)
                          for c in self.conv.front_curves]
        self.msg_lat = [rng(self.frames[k], c.field_of_view, c.min_range, c.max_range)
                        for k, c in zip(("lateral_left", "lateral_right"), self.conv.lateral_curves)]
        # nose reference: the offset varies with gamma and l, so the lower bound is 0
        # (a target behind the nose plane reads -Inf); sensor reference: the sensors' own
        self.msg_dist = rng(self.frames["front"], max(c.field_of_view for c in self.conv.front_curves),
                            0.0 if self.distance_reference == "nose" else min(c.min_range for c in self.conv.front_curves),
                            max(c.max_range for c in self.conv.front_curves))
        self.msg_imu_c, self.msg_imu_f = Imu(), Imu()
        for m, key in ((self.msg_imu_c, "chassis"), (self.msg_imu_f, "front_imu")):
            m.header.frame_id = self.frames[key]
            m.angular_velocity_covariance[0] = m.linear_acceleration_covariance[0] = -1.0
        self.msg_servo = JointState(name=[self.servo_joint], position=[0.0])

    @staticmethod
    def _set_range(m: Range, stamp, distance: float, variance: float) -> Range:
        m.header.stamp = stamp
        m.range = float(distance)
        m.variance = float(variance)
        return m

    def _set_imu(self, m: Imu, stamp, roll: float, pitch: float, var: tuple[float, float], valid: bool) -> Imu:
        m.header.stamp = stamp
        q = m.orientation
        q.x, q.y, q.z, q.w = quaternion_from_rpy(roll, pitch, 0.0)
        c = m.orientation_covariance
        if valid:
            c[0], c[4], c[8] = var[0], var[1], self.yaw_variance
        else:  # REP 145: orientation not provided
            c[0], c[4], c[8] = -1.0, 0.0, 0.0
        return m

    def _publish_frame(self, f: sb.SensorFrame) -> None:
        now = self.clock.now()
        self.frame_times.append(now)
        self.last_frame = now
        self.last_flags = f.flags
        fresh_ir = not f.flags & sb.FLAG_IR_STALE
        if fresh_ir:  # l places the nose for ir/distance, published with the fresh IR samples only
            self._update_elongation()
        r: BoardReadings = self.conv.convert(f, self.elongation, self.geometry if self.distance_reference == "nose"
                                             else None)
        stamp = self.get_clock().now().to_msg()
        if fresh_ir:
            for pub, m, reading in zip(self.pub_front, self.msg_front, r.front):
                pub.publish(self._set_range(m, stamp, reading.distance, reading.variance))
            for pub, m, reading in zip(self.pub_lat, self.msg_lat, r.lateral):
                pub.publish(self._set_range(m, stamp, reading.distance, reading.variance))
            self.pub_dist.publish(self._set_range(self.msg_dist, stamp, r.distance_from_nose, r.fused.variance))
        if now >= self._imu_due or now < self._imu_due - 1.0:  # due, or the clock went back (reset)
            self._imu_due = now + self._imu_spacing
            self.pub_imu_c.publish(self._set_imu(self.msg_imu_c, stamp, r.chassis_roll, r.chassis_pitch,
                                                 r.chassis_variance, r.chassis_valid))
            self.pub_imu_f.publish(self._set_imu(self.msg_imu_f, stamp, r.front_roll, r.front_pitch,
                                                 r.front_variance, r.front_valid and r.chassis_valid))
        # the support's angle with each IR sample: the pose the ranges were measured from
        if math.isfinite(r.servo_angle) and fresh_ir:
            self.msg_servo.header.stamp = stamp
            self.msg_servo.position[0] = float(r.servo_angle)
            self.pub_servo.publish(self.msg_servo)
        self.last_servo = r.servo_angle
        for w in r.warnings:
            self.get_logger().warning(f"sensor board: {w}", throttle_duration_sec=5.0)

    def _publish_status(self) -> None:
        now = self.clock.now()
        with self.lock:
            s = self.decoder.stats.as_dict()
        alive = self.link.connected and now - self.last_frame < self.frame_timeout
        rate = sum(1 for t in list(self.frame_times) if now - t <= 1.0)
        m = SensorBoardStatus()
        m.header.stamp = self.get_clock().now().to_msg()
        m.connected = alive
        m.port = self.port
        m.protocol_version = int(s["last_version"])
        m.frames_ok = s["frames_ok"]
        m.frames_rejected = s["frames_rejected"]
        m.checksum_errors = s["checksum_errors"]
        m.length_errors = s["length_errors"]
        m.version_errors = s["version_errors"] + s["type_errors"]
        m.sequence_gaps = s["sequence_gaps"]
        m.bytes_discarded = s["bytes_discarded"]
        m.reconnects = self.link.reconnects
        m.frame_rate = float(rate)
        self.pub_status.publish(m)
        if not self.link.connected:
            level, msg = DiagnosticStatus.ERROR, f"device not open: {self.link.last_error or 'closed'}"
        elif not alive:
            level, msg = DiagnosticStatus.ERROR, "no valid frame (wrong baud rate? board off?)"
        elif rate < 0.5 * sb.FRAME_RATE_HZ or self.last_flags:
            level = DiagnosticStatus.WARN
            flags = [n for b, n in sb.FLAG_NAMES.items() if self.last_flags & b]
            msg = f"frame rate {rate} Hz" + (f", flags: {','.join(flags)}" if flags else "")
        else:
            level, msg = DiagnosticStatus.OK, f"{rate} frames/s"
        values = dict(s, reconnects=self.link.reconnects, losses=self.link.losses, frame_rate=rate,
                      ir_outliers=self.conv.outliers, ir_invalid=self.conv.invalid_readings,
                      nose_distance_invalid=self.conv.nose_distance_invalid,
                      publish_errors=self.publish_errors, port=self.port, baud_rate=self.baud,
                      servo_angle=self.last_servo, flags=hex(self.last_flags), clock=self.clock.describe(),
                      scheduler=self.scheduler)
        arr = DiagnosticArray()
        arr.header.stamp = m.header.stamp
        arr.status = [diag_status(f"{self.get_name()}: sensor board", self.port, level, msg, values)]
        self.pub_diag.publish(arr)

    def destroy_node(self) -> None:
        self.polled.destroy()
        super().destroy_node()

    def close(self) -> None:
        self._stop.set()
        self.thread.join(timeout=2.0)
        self.link.close()


main = node_main("sensor_board_driver", __doc__, SensorBoardDriver, parameters=PARAMETERS)


if __name__ == "__main__":
    sys.exit(main())
