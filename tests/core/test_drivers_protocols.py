"""Sensor-board frames and motor-board AT protocol: exact decoding, fuzzing, counters."""

from __future__ import annotations

import os
import random
import sys
from pathlib import Path

import pytest
import serial

from b2p2_core.protocols import motor_board as mb
from b2p2_core.protocols import sensor_board as sb
from b2p2_core.protocols.crc import crc16_ccitt
from b2p2_core.protocols.motor_board_client import BoardError, BoardTimeout, MotorBoardClient
from b2p2_core.protocols.motor_board_emulator import MotorBoardEmulator

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ros"))  # the shared fakes (ROS-free)
from drivers_fakes import MotorBoardSim, PtyDevice  # noqa: E402


def random_frame(rng: random.Random) -> sb.SensorFrame:
    return sb.SensorFrame(
        timestamp_ms=rng.randrange(2**32),
        ir_front_mv=tuple(rng.randrange(65536) for _ in range(4)),  # type: ignore[arg-type]
        ir_lateral_mv=(rng.randrange(65536), rng.randrange(65536)),
        chassis_raw=(rng.randrange(2048), rng.randrange(2048)), front_raw=rng.randrange(2048),
        servo_cdeg=rng.randrange(-32768, 32768), flags=rng.randrange(256))


def test_crc_check_value():
    assert crc16_ccitt(b"123456789") == 0x29B1
    assert crc16_ccitt(b"") == 0xFFFF


def test_frame_layout_and_round_trip_exact():
    rng = random.Random(1)
    enc = sb.SensorFrameEncoder(first_seq=65530)
    frames = [random_frame(rng) for _ in range(200)]
    data = b"".join(enc.encode(f) for f in frames)
    assert len(data) == 200 * sb.FRAME_SIZE == 200 * 34
    assert data[:2] == sb.SYNC and data[2] == 1 and data[3] == 1 and data[6] == 25
    dec = sb.FrameDecoder()
    out = dec.feed(data)
    assert len(out) == 200
    for i, (a, b) in enumerate(zip(frames, out)):
        assert b == a.with_(seq=(65530 + i) & 0xFFFF)
    assert dec.stats.frames_rejected == 0 and dec.stats.sequence_gaps == 0  # wrap 65535 -> 0 is no gap
    assert dec.stats.bytes_discarded == 0


def test_every_split_point():
    enc = sb.SensorFrameEncoder()
    data = b"".join(enc.encode(random_frame(random.Random(i))) for i in range(3))
    for cut in range(len(data) + 1):
        dec = sb.FrameDecoder()
        assert len(dec.feed(data[:cut]) + dec.feed(data[cut:])) == 3
        assert dec.pending == 0


def test_byte_by_byte():
    enc = sb.SensorFrameEncoder()
    data = b"".join(enc.encode(sb.SensorFrame()) for _ in range(5))
    dec = sb.FrameDecoder()
    got = [f for b in data for f in dec.feed(bytes([b]))]
    assert len(got) == 5


def test_rejection_reasons_counted():
    enc = sb.SensorFrameEncoder()
    good = enc.encode(sb.SensorFrame())
    bad_crc = bytearray(enc.encode(sb.SensorFrame()))
    bad_crc[10] ^= 0x55
    body = bytearray(enc.encode(sb.SensorFrame()))
    body[2] = 9  # version 9 with a valid CRC
    import struct
    body[-2:] = struct.pack("<H", crc16_ccitt(body[2:-2]))
    typ = bytearray(enc.encode(sb.SensorFrame()))
    typ[3] = 7
    typ[-2:] = struct.pack("<H", crc16_ccitt(typ[2:-2]))
    short = bytearray(sb.SYNC + bytes([1, 1, 0, 0, 3, 1, 2, 3]))
    short += struct.pack("<H", crc16_ccitt(short[2:]))
    too_long = sb.SYNC + bytes([1, 1, 0, 0, 200])
    truncated = enc.encode(sb.SensorFrame())[:20]
    final = enc.encode(sb.SensorFrame())
    dec = sb.FrameDecoder()
    out = dec.feed(good + bytes(bad_crc) + bytes(body) + bytes(typ) + bytes(short) + too_long + truncated + final)
    s = dec.stats
    assert [f.seq for f in out] == [0, 5]
    assert s.checksum_errors == 1 and s.version_errors == 1 and s.type_errors == 1
    assert s.length_errors == 3  # short payload, length 200, truncated frame
    assert s.sequence_gaps == 4
    assert s.frames_rejected == 6


def test_duplicates_and_restart():
    dec = sb.FrameDecoder()
    f = sb.encode_frame(sb.SensorFrame(seq=10))
    out = dec.feed(f + f + sb.encode_frame(sb.SensorFrame(seq=11)) + sb.encode_frame(sb.SensorFrame(seq=3)))
    assert [x.seq for x in out] == [10, 11, 3]
    assert dec.stats.duplicates == 1 and dec.stats.sequence_resets == 1 and dec.stats.sequence_gaps == 0


def test_encoder_rejects_out_of_range():
    with pytest.raises(ValueError):
        sb.encode_frame(sb.SensorFrame(ir_front_mv=(70000, 0, 0, 0)))


def _mutate(rng: random.Random, data: bytes) -> bytes:
    b = bytearray(data)
    for _ in range(rng.randint(1, 6)):
        op = rng.randrange(4)
        i = rng.randrange(len(b)) if b else 0
        if op == 0 and b:
            b[i] = rng.randrange(256)
        elif op == 1:
            b[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif op == 2 and b:
            del b[i:i + rng.randint(1, 10)]
        else:
            b[i:i] = sb.SYNC + bytes([1, 1, rng.randrange(256), rng.randrange(256), rng.randrange(70)])
    return bytes(b)


def test_fuzz_never_crashes_and_recovers_following_frames():
    """5000 random and mutated streams: no exception, every valid frame after the garbage decoded."""
    rng = random.Random(42)
    enc = sb.SensorFrameEncoder()
    for trial in range(5000):
        if trial % 2:
            garbage = bytes(rng.randrange(256) for _ in range(rng.randint(0, 200)))
        else:
            garbage = _mutate(rng, b"".join(enc.encode(random_frame(rng)) for _ in range(rng.randint(1, 3))))
        dec = sb.FrameDecoder(max_buffer=512)
        # garbage may contain accidental frames; the clean tail must all come out, in order
        tail_frames = [random_frame(rng) for _ in range(3)]
        start = rng.randrange(60000)
        tail = b"".join(sb.encode_frame(f.with_(seq=start + k)) for k, f in enumerate(tail_frames))
        stream = garbage + tail
        out = []
        i = 0
        while i < len(stream):
            n = rng.randint(1, 64)
            out += dec.feed(stream[i:i + n])
            assert dec.pending <= 512
            i += n
        got = [f for f in out if f.seq in (start, start + 1, start + 2)]
        assert [f.seq for f in got][-3:] == [start, start + 1, start + 2], trial
        assert got[-3:] == [f.with_(seq=start + k) for k, f in enumerate(tail_frames)]
        s = dec.stats
        assert s.bytes_received == len(stream)


def test_wrong_baud_rate_garbage_only_rejected():
    """Bytes at the wrong baud rate look like noise: no frame invented, all counted discarded."""
    rng = random.Random(7)
    noise = bytes(rng.choice([0x00, 0x80, 0xF8, 0xFE, 0xE0, 0x1C, 0xB2]) for _ in range(20000))
    dec = sb.FrameDecoder()
    assert dec.feed(noise) == []
    assert dec.stats.bytes_discarded + dec.pending == len(noise)


def test_bounded_buffer_with_huge_feed():
    dec = sb.FrameDecoder(max_buffer=256)
    enc = sb.SensorFrameEncoder()
    blob = os.urandom(100_000) + b"".join(enc.encode(sb.SensorFrame()) for _ in range(10))
    out = dec.feed(blob)
    assert len([f for f in out if f.seq < 10]) >= 10 - 0
    assert dec.pending <= 256


# ----------------------------------------------------------------------------- AT

def test_at_format_and_parse():
    assert mb.format_command("") == b"AT*15\r"
    line = mb.format_command("+VEL", -1200)
    assert line.startswith(b"AT+VEL=-1200*") and line.endswith(b"\r")
    r = mb.parse_reply(b"+STA:1,1,10,-5,NA,251,21*" + b"%02X" % mb.checksum(b"+STA:1,1,10,-5,NA,251,21") + b"\r\n")
    st = mb.FullStatus.from_reply(r)
    assert st == mb.FullStatus(True, 1, 10, -5, None, 251, 0x21)
    for bad in [b"+STA:1*00", b"OK", b"\xff\xfe*00", b"+VEL:1,2,3*ZZ", b"x" * 200]:
        with pytest.raises(mb.ProtocolError):
            mb.parse_reply(bad)


def test_emulator_commands():
    b = MotorBoardEmulator("front_joint")
    send = lambda *a: mb.parse_reply(b.feed(mb.format_command(*a)))  # noqa: E731
    assert send("").keyword == "OK"
    assert send("I").fields == ("front_joint", mb.FIRMWARE_VERSION)
    r = send("+POS", 100)
    assert r.is_error and r.error_code == mb.ERR_NOT_ENABLED
    assert send("+EN", 1).keyword == "EN" and b.state.mode == mb.MODE_HOLD
    b.state.position = 40
    assert mb.ShortStatus.from_reply(send("+POS", 100, 50)) == mb.ShortStatus(40, 0, 0)
    assert (b.state.mode, b.state.setpoint, b.state.velocity_limit) == (mb.MODE_POSITION, 100, 50)
    assert send("+VEL", "x").error_code == mb.ERR_BAD_ARGUMENT
    assert send("+FOO").error_code == mb.ERR_UNKNOWN_COMMAND
    assert send("+WDT", 100).fields == ("100",)
    b.state.last_command_time -= 1.0
    assert b.check_watchdog() and b.state.mode == mb.MODE_HOLD and b.state.faults & mb.FAULT_COMMUNICATION
    assert send("+VEL", 5).error_code == mb.ERR_FAULT
    assert send("+CLR").fields == ("0",)
    assert send("+VEL", 5).keyword == "VEL"
    assert send("+EN", 0).keyword == "EN" and b.state.mode == mb.MODE_DISABLED
    assert mb.parse_reply(b.feed(b"AT+VEL=1*00\r")).error_code == mb.ERR_CHECKSUM
    assert mb.parse_reply(b.feed(b"A" * 300 + b"\r")).error_code == mb.ERR_LINE_TOO_LONG


def test_emulator_fuzz_never_raises():
    rng = random.Random(3)
    b = MotorBoardEmulator("left_track_joint")
    for _ in range(3000):
        junk = bytes(rng.randrange(256) for _ in range(rng.randint(0, 40)))
        if rng.random() < 0.5:
            junk += mb.format_command(rng.choice(["+VEL", "+POS", "+EN", "+STA?", "I", ""]),
                                      *([rng.randint(-5, 5)] if rng.random() < 0.5 else []))
        for line in mb.LineSplitter().feed(b.feed(junk)):
            mb.parse_reply(line)  # every reply is well formed
    assert b.state.commands > 0


def test_client_over_real_pty_with_retry(tmp_path):
    t = MotorBoardSim(PtyDevice(tmp_path / "motor"), "right_track_joint", drop_first=1)
    t.start()
    try:
        port = serial.Serial(t.path, mb.BAUD_RATE, timeout=0.01)
        c = MotorBoardClient(port, timeout=0.1, retries=2)
        r = c.command("I")
        assert r.fields[0] == "right_track_joint"
        assert c.stats.retries == 1 and c.stats.timeouts == 1
        c.command("+EN", 1)
        st = mb.ShortStatus.from_reply(c.command("+VEL", 1234))
        assert st.faults == 0 and t.board.state.setpoint == 1234
        with pytest.raises(BoardError) as e:
            c.command("+WDT", 99999)
        assert e.value.code == mb.ERR_OUT_OF_RANGE
        t.drop_first = 10
        with pytest.raises(BoardTimeout):
            c.command("+STA?")
        assert c.stats.timeouts == 1 + 3
        port.close()
    finally:
        t.stop()
        t.dev.close()
