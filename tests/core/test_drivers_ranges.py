"""IR filtering, fusion, frame conversion, and the motor channel over a real pty."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

from b2p2_core.protocols import motor_board as mb
from b2p2_core.protocols import sensor_board as sb
from b2p2_core.protocols.motor_link import JointCommand, MotorChannel
from b2p2_core.sensors.board import SensorBoardConverter, nose_offset
from b2p2_core.sensors.range_filter import RangeFilter, SensorReading, fuse

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ros"))  # the shared fakes (ROS-free)
from drivers_fakes import MotorBoardSim, PtyDevice  # noqa: E402
from ros_harness import wait_for  # noqa: E402


def test_median_rejects_spikes_and_follows_steps():
    f = RangeFilter(window=5, outlier_threshold=0.05)
    for _ in range(5):
        f.update(0.30)
    assert f.update(0.70) == 0.30 and f.update(math.nan) == 0.30 and f.outliers == 1
    for _ in range(3):
        v = f.update(0.50)
    assert v == 0.50  # a real step passes once it holds the majority
    for _ in range(3):
        v = f.update(math.inf)
    assert v == math.inf
    assert RangeFilter(window=1).update(-math.inf) == -math.inf


def _r(d, var=1e-4, lo=0.1, hi=0.8):
    return SensorReading(d, var, lo, hi)


def test_fusion_weights_gates_and_foldback():
    f = fuse([_r(0.30, 1e-4), _r(0.32, 4e-4)])
    assert f.valid and f.distance == pytest.approx((0.30 / 1e-4 + 0.32 / 4e-4) / (1 / 1e-4 + 1 / 4e-4))
    assert f.variance < 1e-4
    f = fuse([_r(0.30), _r(0.31), _r(0.75)])          # an inconsistent reading is gated out
    assert f.used == (0, 1)
    # short-range sensor sees 5 cm: the long-range ones (min 10 cm) read fold-back nonsense
    f = fuse([_r(0.05, 1e-5, 0.03, 0.3), _r(0.45, 1e-4, 0.10, 0.8)])
    assert f.used == (0,) and f.distance == pytest.approx(0.05)
    assert fuse([_r(-math.inf, 0, 0.03, 0.3), _r(math.nan)]).distance == -math.inf
    assert fuse([_r(math.inf, 0, 0.03, 0.3), _r(math.inf), _r(math.nan)]).distance == math.inf
    assert math.isnan(fuse([_r(math.nan), _r(math.nan)]).distance)


def test_a_stale_ir_frame_repeats_the_last_fresh_readings_and_feeds_no_filter():
    c = SensorBoardConverter.from_config({"filter_window": 3})
    g = {"axle_2_3_min": 0.23, "pulley_radius": 0.06, "axle_1_2": 0.32, "support_x": 0.32}
    mvs = tuple(round(1000 * cv.distance_to_voltage(0.6)) for cv in c.front_curves)
    first = sb.SensorFrame(ir_front_mv=mvs, ir_lateral_mv=(800, 800), front_raw=1024)  # type: ignore
    stale = sb.SensorFrame(ir_front_mv=(400, 400, 400, 400), ir_lateral_mv=(400, 400), front_raw=1200,  # type: ignore
                           flags=sb.FLAG_IR_STALE)
    before = c.convert(stale, 0.1, g)                      # nothing fresh yet: the filters' start
    assert all(math.isnan(x.distance) for x in before.front + before.lateral)
    fresh = c.convert(first, 0.1, g)
    again = c.convert(stale, 0.2, g)                       # other mV: ignored, they are repeats
    assert [x.distance for x in again.front + again.lateral] == [x.distance for x in fresh.front + fresh.lateral]
    assert again.fused.distance == fresh.fused.distance
    assert again.gamma != fresh.gamma                      # the inclinometers are read anew
    assert again.distance_from_nose != fresh.distance_from_nose  # the nose moved with gamma and l
    c.reset_filters()
    assert all(math.isnan(x.distance) for x in c.convert(stale, 0.1, g).front)


def test_converter_flags_and_nose_distance():
    c = SensorBoardConverter.from_config({"filter_window": 1})
    mvs = tuple(round(1000 * cv.distance_to_voltage(0.4)) for cv in c.front_curves)
    fr = sb.SensorFrame(ir_front_mv=mvs, ir_lateral_mv=(sb.INVALID_MV, 400), front_raw=1024)  # type: ignore
    g = {"axle_2_3_min": 0.23, "pulley_radius": 0.06, "axle_1_2": 0.32, "support_x": 0.32}
    r = c.convert(fr, elongation=0.1, geometry=g)
    assert r.fused.used == (2, 3) and r.fused.distance == pytest.approx(0.4, abs=2e-3)  # 30 cm sensors: +Inf
    assert r.front[0].distance == math.inf and math.isnan(r.lateral[0].distance)
    assert r.distance_from_nose == pytest.approx(r.fused.distance - nose_offset(0.0, 0.1, 0.23, 0.06, 0.32, 0.32))
    r = c.convert(fr.with_(flags=sb.FLAG_IR_WARMUP | sb.FLAG_FRONT_INCLINOMETER_FAULT), 0.1, g)
    assert all(math.isnan(x.distance) for x in r.front) and not r.front_valid and r.warnings
    with pytest.raises(ValueError):
        SensorBoardConverter.from_config({"front_models": ["GP2D12"]})


def test_nose_distance_invalid_when_front_inclinometer_faulty():
    """Nose reference (geometry given) with the front inclinometer fault flag: NaN, counted and
    warned, never the sensor-referenced value; the sensor reference is unaffected."""
    c = SensorBoardConverter.from_config({"filter_window": 1})
    mvs = tuple(round(1000 * cv.distance_to_voltage(0.4)) for cv in c.front_curves)
    fr = sb.SensorFrame(ir_front_mv=mvs, ir_lateral_mv=(400, 400), front_raw=1024)  # type: ignore
    g = {"axle_2_3_min": 0.23, "pulley_radius": 0.06, "axle_1_2": 0.32, "support_x": 0.32}
    faulty = fr.with_(flags=sb.FLAG_FRONT_INCLINOMETER_FAULT)
    r = c.convert(faulty, 0.1, g)
    assert r.fused.valid and r.fused.distance == pytest.approx(0.4, abs=2e-3)
    assert math.isnan(r.distance_from_nose) and not r.front_valid
    assert c.nose_distance_invalid == 1 and any("ir/distance invalid" in w for w in r.warnings)
    r = c.convert(faulty, 0.1, None)                       # sensor reference: the fused value
    assert r.distance_from_nose == r.fused.distance and c.nose_distance_invalid == 1
    r = c.convert(fr, 0.1, g)                              # fault gone: the nose distance is back
    assert r.distance_from_nose == pytest.approx(r.fused.distance - nose_offset(0.0, 0.1, 0.23, 0.06, 0.32, 0.32))
    assert c.nose_distance_invalid == 1


def test_motor_channel_si_conversion_and_identity_check(tmp_path):
    b = MotorBoardSim(PtyDevice(tmp_path / "motor"), "front_joint")
    b.start()
    try:
        ch = MotorChannel("front_joint", b.path, reply_timeout=0.1)
        ch.cycle(JointCommand(mb.MODE_POSITION, 0.5, 0.2))
        k = mb.DEFAULT_COUNTS_PER_UNIT["front_joint"]
        assert b.board.state.setpoint == round(0.5 * k) and b.board.state.velocity_limit == round(0.2 * k)
        assert ch.fb.connected and ch.fb.mode == mb.MODE_POSITION and b.board.state.watchdog_ms == 250
        ch.cycle(JointCommand(mb.MODE_VELOCITY, math.nan))  # NaN set-point: hold, never garbage on the wire
        assert b.board.state.mode == mb.MODE_HOLD
        ch.close()
        assert not b.board.state.enabled
        wrong = MotorChannel("elongation_joint", b.path, reply_timeout=0.1)
        wrong.cycle(JointCommand(mb.MODE_VELOCITY, 0.01))
        assert not wrong.fb.connected and "front_joint" in wrong.fb.last_error
        assert b.board.state.mode != mb.MODE_VELOCITY
        wrong.close()
    finally:
        b.stop()
        b.dev.close()


def test_motor_channel_clears_a_watchdog_fault_once_commands_flow_again(tmp_path):
    """The board's command watchdog fires while the host is silent (the board holds, latches
    FAULT_COMMUNICATION and refuses +VEL): the next cycle that reaches the board clears it
    and the motor follows commands again. A latched fault of another kind is never cleared."""
    b = MotorBoardSim(PtyDevice(tmp_path / "motor"), "left_track_joint")
    b.start()
    s = b.board.state
    try:
        ch = MotorChannel("left_track_joint", b.path, reply_timeout=0.1, board_watchdog_ms=30)
        go = JointCommand(mb.MODE_VELOCITY, 0.1)
        ch.cycle(go)
        assert s.mode == mb.MODE_VELOCITY and s.faults == mb.FAULT_NONE and s.watchdog_ms == 30
        wait_for(lambda: s.faults & mb.FAULT_COMMUNICATION, 5.0, what="the board's watchdog (host silent)")
        assert s.mode == mb.MODE_HOLD and ch.watchdog_recoveries == 0
        ch.cycle(go)       # +VEL refused (fault latched): the fault is read back and cleared
        assert s.faults == mb.FAULT_NONE and ch.watchdog_recoveries == 1
        ch.cycle(go)
        assert s.mode == mb.MODE_VELOCITY and s.setpoint == round(0.1 * ch.k) and ch.fb.faults == mb.FAULT_NONE

        s.faults |= mb.FAULT_OVERTEMPERATURE
        wait_for(lambda: s.faults & mb.FAULT_COMMUNICATION, 5.0, what="the board's watchdog again")
        for _ in range(3):
            ch.cycle(go)
        assert s.faults == mb.FAULT_OVERTEMPERATURE | mb.FAULT_COMMUNICATION and s.mode == mb.MODE_HOLD
        assert ch.watchdog_recoveries == 1 and ch.fb.faults == s.faults
        ch.close()
    finally:
        b.stop()
        b.dev.close()
