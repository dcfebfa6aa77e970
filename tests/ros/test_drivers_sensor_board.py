"""sensor_board_driver over DDS against a real pseudo-terminal (pty + pyserial)."""

from __future__ import annotations

import contextlib
import math
import random
import threading

import pytest
from drivers_fakes import PtyDevice, SensorBoardStreamer, sensor_garbage
from ros_harness import python_node, spinning_node, wait_for

from b2p2_core.protocols import sensor_board as sb
from b2p2_core.sensors.inclinometer import DualAxisInclinometer, SingleAxisInclinometer
from b2p2_core.sensors.sharp import DEFAULT_FRONT_MODELS, DEFAULT_LATERAL_MODEL, SharpCurve

CURVES = [SharpCurve.from_datasheet(m) for m in DEFAULT_FRONT_MODELS]
LAT = SharpCurve.from_datasheet(DEFAULT_LATERAL_MODEL)
CHASSIS = DualAxisInclinometer()
FRONT = SingleAxisInclinometer()


def mv(curve: SharpCurve, d: float) -> int:
    return int(round(1000 * curve.distance_to_voltage(d)))


class Scene:
    """What the fake board measures; mutable from the test thread."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.distance = 0.25
        self.roll, self.pitch, self.gamma = 0.1, -0.2, 0.3
        self.override: tuple[int, int, int, int] | None = None

    def frame(self) -> sb.SensorFrame:
        with self.lock:
            front = self.override or tuple(mv(c, self.distance) for c in CURVES)
            cx, cy = CHASSIS.angles_to_raw(self.roll, self.pitch)
            return sb.SensorFrame(ir_front_mv=front, ir_lateral_mv=(mv(LAT, 0.5), mv(LAT, math.inf)),  # type: ignore
                                  chassis_raw=(round(cx), round(cy)), front_raw=round(FRONT.gamma_to_raw(self.gamma)),
                                  servo_cdeg=-1234, flags=0)


class Listener:
    def __init__(self, node) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import Imu, JointState, Range

        from b2p2_msgs.msg import SensorBoardStatus

        self.msgs: dict[str, list] = {}
        for topic, typ, qos in [("ir/front_0", Range, qos_profile_sensor_data),
                                ("ir/front_2", Range, qos_profile_sensor_data),
                                ("ir/front_3", Range, qos_profile_sensor_data),
                                ("ir/lateral_left", Range, qos_profile_sensor_data),
                                ("ir/lateral_right", Range, qos_profile_sensor_data),
                                ("ir/distance", Range, qos_profile_sensor_data),
                                ("imu/chassis", Imu, qos_profile_sensor_data),
                                ("imu/front", Imu, qos_profile_sensor_data),
                                ("sensor_board/status", SensorBoardStatus, 10),
                                ("sensor_board/joint_states", JointState, 10),
                                ("/diagnostics", DiagnosticArray, 10)]:
            self.msgs[topic] = []
            node.create_subscription(typ, topic, lambda m, t=topic: self.msgs[t].append(m), qos)

    def last(self, topic: str):
        return self.msgs[topic][-1] if self.msgs[topic] else None


@pytest.fixture
def rig(tmp_path, processes):
    dev = PtyDevice(tmp_path / "sensor_board")
    scene = Scene()
    streamer = SensorBoardStreamer(dev, scene.frame)
    streamer.start()
    proc = processes.start(python_node("b2p2_control.nodes.sensor_board_driver", "--ros-args",
                                       "-p", f"port:={dev.link}", "-p", "filter_window:=1",
                                       "-p", "status_rate:=10.0", "-p", "reconnect_period:=0.1",
                                       "-p", "distance_reference:=sensor"), name="sensor_board_driver")
    yield dev, scene, streamer, proc
    streamer.stop()
    dev.close()


@contextlib.contextmanager
def connected_listener():
    """A spinning listener node, once the driver says its board is connected."""
    with spinning_node("listener") as (node, spin):
        L = Listener(node)
        wait_for(lambda: L.last("sensor_board/status") is not None and L.last("sensor_board/status").connected, 30,
                 spin, "connected")
        yield node, spin, L


def test_valid_stream_decodes_exactly(rig):
    dev, scene, streamer, proc = rig
    with spinning_node("listener") as (node, spin):
        L = Listener(node)
        wait_for(lambda: len(L.msgs["ir/front_3"]) >= 5 and len(L.msgs["imu/front"]) >= 5 and
                 L.msgs["sensor_board/joint_states"], 30, spin, "ranges, imu, servo")
        r = L.last("ir/front_3")
        assert r.range == pytest.approx(0.25, abs=2e-3)  # mV quantisation only
        assert r.radiation_type == 1 and r.min_range == pytest.approx(0.10) and r.max_range == pytest.approx(0.80)
        assert r.variance > 0 and r.header.frame_id == "ir_support_link"
        assert math.isinf(L.last("ir/front_0").range) is False
        assert L.last("ir/lateral_left").range == pytest.approx(0.5, abs=5e-3)
        assert L.last("ir/lateral_right").range == math.inf          # REP 117: nothing in range
        d = L.last("ir/distance")
        assert d.range == pytest.approx(0.25, abs=2e-3) and 0 < d.variance < r.variance
        imu = L.last("imu/chassis")
        q = imu.orientation
        roll = math.atan2(2 * (q.w * q.x + q.y * q.z), 1 - 2 * (q.x ** 2 + q.y ** 2))
        pitch = math.asin(2 * (q.w * q.y - q.z * q.x))
        assert roll == pytest.approx(0.1, abs=3e-3) and pitch == pytest.approx(-0.2, abs=3e-3)
        servo = L.last("sensor_board/joint_states")
        assert servo.name == ["ir_support_joint"] and servo.position[0] == pytest.approx(math.radians(-12.34))
        assert list(imu.angular_velocity_covariance)[0] == -1.0 and list(imu.linear_acceleration_covariance)[0] == -1.0
        assert imu.orientation_covariance[8] == pytest.approx(1e6) and 0 < imu.orientation_covariance[0] < 1e-3
        fq = L.last("imu/front").orientation
        assert 2 * math.asin(fq.y) == pytest.approx(-0.3, abs=3e-3) or math.asin(2 * (fq.w * fq.y - fq.z * fq.x)) == \
            pytest.approx(-0.3, abs=3e-3)
        # REP 117 classes: too close (-Inf: between the curve's peak and min_range, where the
        # output is above the voltage at min_range), out of range (+Inf), invalid (NaN)
        c0 = CURVES[0]
        too_close = mv(c0, 0.5 * (c0.peak_distance + c0.min_range))
        assert too_close > 1000 * c0.voltage_at_min_range
        with scene.lock:
            scene.override = (too_close, 5000, sb.INVALID_MV, 100)
        wait_for(lambda: L.last("ir/front_0").range == -math.inf and L.last("ir/front_3").range == math.inf and
                 math.isnan(L.last("ir/front_2").range), 10, spin, "REP 117 classes")
        r0 = L.last("ir/front_0")
        assert r0.min_range == pytest.approx(c0.min_range) and r0.max_range == pytest.approx(c0.max_range)
        wait_for(lambda: L.last("sensor_board/status") is not None and L.last("sensor_board/status").frame_rate > 50,
                 10, spin, "status at the board's rate")
        st = L.last("sensor_board/status")
        assert st.connected and st.frames_rejected == 0 and st.protocol_version == 1
        # the inclinometers at imu_rate (25 Hz), the fresh IR samples with every frame (100 Hz)
        n_ir, n_imu, sent = len(L.msgs["ir/front_3"]), len(L.msgs["imu/chassis"]), streamer.sent
        wait_for(lambda: len(L.msgs["ir/front_3"]) >= n_ir + 200, 20, spin, "200 more frames")
        # never faster than imu_rate (0.9 / imu_rate apart at least, on the host's clock), and one
        # in four frames or so: a starved streamer sends fewer frames per second, not more
        imu = L.msgs["imu/chassis"][n_imu:]
        t = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in imu]
        assert min(b - a for a, b in zip(t, t[1:])) >= 0.9 / 25 - 1e-3
        ratio = len(imu) / (len(L.msgs["ir/front_3"]) - n_ir)
        assert ratio > 0.15, f"imu/chassis per frame {ratio:.2f} (streamed {streamer.sent - sent})"
        assert proc.alive()


def test_garbage_bursts_and_corruption_counted_frames_recovered(rig):
    dev, scene, streamer, proc = rig
    rng = random.Random(5)
    with connected_listener() as (node, spin, L):
        base = L.last("sensor_board/status").frames_ok
        # 200 injections: random garbage, corrupted copies of frames, truncated frames, fake syncs
        enc = sb.SensorFrameEncoder(first_seq=40000)
        for k in range(200):
            junk = sensor_garbage(rng, k % 4, enc, scene.frame())
            streamer.inject(junk)
            if k % 20 == 0:
                spin(0.01)
        # a burst: 300 valid frames at once
        burst = b"".join(streamer.enc.encode(scene.frame()) for _ in range(300))
        streamer.inject(burst)
        sent_before = streamer.sent
        wait_for(lambda: streamer.sent > sent_before + 50, 20, spin, "stream goes on")
        wait_for(lambda: L.last("sensor_board/status").checksum_errors > 0 and
                 L.last("sensor_board/status").length_errors > 0, 20, spin, "rejections counted")
        st = L.last("sensor_board/status")
        assert st.frames_rejected >= 100 and st.bytes_discarded > 0
        # every valid frame came through: frames_ok grows by everything the streamer sent
        target = streamer.sent
        wait_for(lambda: L.last("sensor_board/status").frames_ok >= base + 300 + (target - sent_before) - 5, 20, spin,
                 "frames after garbage recovered")
        assert proc.alive()
        # the node stays responsive: its parameter service answers
        from rcl_interfaces.srv import GetParameters
        cli = node.create_client(GetParameters, "/sensor_board_driver/get_parameters")
        wait_for(cli.service_is_ready, 10, spin, "parameter service")
        fut = cli.call_async(GetParameters.Request(names=["port"]))
        wait_for(fut.done, 5, spin, "parameter reply")
        assert fut.result().values[0].string_value == str(dev.link)


def test_unplug_replug_and_wrong_baud(rig):
    dev, scene, streamer, proc = rig
    with connected_listener() as (node, spin, L):
        streamer.paused.set()
        dev.unplug()
        wait_for(lambda: not L.last("sensor_board/status").connected, 10, spin, "disconnect seen")
        wait_for(lambda: L.last("/diagnostics").status[0].level == b"\x02", 10, spin, "diagnostics ERROR")
        n = len(L.msgs["imu/chassis"])
        dev.replug()  # a new pty behind the same symlink
        streamer.paused.clear()
        wait_for(lambda: L.last("sensor_board/status").connected and len(L.msgs["imu/chassis"]) > n + 20, 20, spin,
                 "reconnected")
        assert L.last("sensor_board/status").reconnects == 1
        # wrong baud rate: the line delivers noise only
        streamer.paused.set()
        rng = random.Random(9)
        stop = threading.Event()

        def noise() -> None:
            while not stop.is_set():
                dev.write(bytes(rng.choice([0x00, 0x80, 0xF8, 0xFE, 0xE0, 0xB2, 0x5A]) for _ in range(64)))
                stop.wait(0.005)

        t = threading.Thread(target=noise, daemon=True)
        t.start()
        try:
            wait_for(lambda: not L.last("sensor_board/status").connected, 10, spin, "no valid frames")
            wait_for(lambda: "no valid frame" in L.last("/diagnostics").status[0].message, 10, spin, "diagnosis")
            assert L.last("/diagnostics").status[0].level == b"\x02"
            ok = L.last("sensor_board/status").frames_ok
            rejected = L.last("sensor_board/status").bytes_discarded
            wait_for(lambda: L.last("sensor_board/status").bytes_discarded > rejected + 1000, 10, spin, "noise counted")
            assert L.last("sensor_board/status").frames_ok == ok
        finally:
            stop.set()
            t.join(2)
        streamer.paused.clear()
        wait_for(lambda: L.last("sensor_board/status").connected, 10, spin, "recovered after noise")
        assert proc.alive()


def settle(L: Listener, spin, quiet: float = 1.0) -> None:
    """Wait until frames_ok has not changed over status messages spanning ``quiet`` s."""
    hist: list = []

    def still() -> bool:
        st = L.last("sensor_board/status")
        t = st.header.stamp.sec + 1e-9 * st.header.stamp.nanosec
        if not hist or hist[-1][0] != t:
            hist.append((t, st.frames_ok))
        recent = [f for (tt, f) in hist if tt >= t - quiet]
        return len(recent) >= 3 and hist[0][0] <= t - quiet and len(set(recent)) == 1 and \
            any(f == recent[0] for tt, f in hist if tt <= t - quiet)

    wait_for(still, 30, spin, "frame counter settled")


def test_node_fuzz_thousands_of_streams_every_following_frame_recovered(rig):
    """3000 garbage chunks (random, bit-flipped frames, truncated frames, fake headers), each
    followed by one valid frame: the node survives and decodes exactly those 3000 frames."""
    dev, scene, streamer, proc = rig
    rng = random.Random(11)
    with connected_listener() as (node, spin, L):
        streamer.paused.set()
        # let the last streamed frames drain, then take the baseline
        settle(L, spin)
        base = L.last("sensor_board/status")
        enc = streamer.enc  # continue the board's own sequence
        other = sb.SensorFrameEncoder(first_seq=30000)
        n = 3000
        blob = bytearray()
        for _ in range(n):
            blob += sensor_garbage(rng, rng.randrange(4), other, scene.frame(), max_junk=60)
            blob += enc.encode(scene.frame())
        off = 0
        while off < len(blob):
            w = dev.write(bytes(blob[off:off + 1024]))
            off += w
            if w == 0:
                spin(0.001)
        wait_for(lambda: L.last("sensor_board/status").frames_ok >= base.frames_ok + n, 60, spin, "all frames")
        settle(L, spin)
        st = L.last("sensor_board/status")
        assert st.frames_ok - base.frames_ok == n
        assert st.sequence_gaps == base.sequence_gaps
        assert st.frames_rejected - base.frames_rejected >= n // 4
        assert proc.alive()
        streamer.paused.clear()


def test_calibration_file_and_spike_rejection(tmp_path, processes):
    """YAML calibration overrides reach the node; the median filter hides one-frame spikes."""
    cal = tmp_path / "cal.yaml"
    cal.write_text("front_3: {model: GP2Y0A21YK0F, max_range: 0.20}\n"
                   "front_2: {points: [[0.08, 2.6], [0.10, 2.4], [0.20, 1.2], [0.40, 0.6], [0.80, 0.3]]}\n")
    dev = PtyDevice(tmp_path / "sensor_board")
    scene = Scene()
    spike = {"n": 0}
    custom = SharpCurve.from_dict({"points": [[0.08, 2.6], [0.10, 2.4], [0.20, 1.2], [0.40, 0.6], [0.80, 0.3]]})

    def frame() -> sb.SensorFrame:
        f = scene.frame()
        mvs = list(f.ir_front_mv)
        mvs[2] = mv(custom, 0.25)
        if spike["n"] > 0:            # a one-frame reflection glitch on front_2
            spike["n"] -= 1
            mvs[2] = mv(custom, 0.70)
        return f.with_(ir_front_mv=tuple(mvs))

    streamer = SensorBoardStreamer(dev, frame)
    streamer.start()
    proc = processes.start(python_node("b2p2_control.nodes.sensor_board_driver", "--ros-args",
                                       "-p", f"port:={dev.link}", "-p", f"calibration_file:={cal}"), name="sbd")
    try:
        with spinning_node("listener") as (node, spin):
            L = Listener(node)
            wait_for(lambda: len(L.msgs["ir/front_2"]) >= 10 and len(L.msgs["ir/front_3"]) >= 10, 30, spin, "ranges")
            assert L.last("ir/front_3").range == math.inf and L.last("ir/front_3").max_range == pytest.approx(0.20)
            assert L.last("ir/front_2").range == pytest.approx(0.25, abs=3e-3)
            n = len(L.msgs["ir/front_2"])
            spike["n"] = 1
            wait_for(lambda: len(L.msgs["ir/front_2"]) > n + 10, 10, spin, "more ranges")
            assert all(abs(m.range - 0.25) < 3e-3 for m in L.msgs["ir/front_2"][n:])  # the spike never shows
            assert proc.alive()
    finally:
        streamer.stop()
        dev.close()
