"""The sensor board's binary stream (protocol version 1).

The board samples its sensors and sends one *measurement frame* every 10 ms (100 Hz) on
a serial line at 115200 baud, 8N1, no flow control. All multi-byte fields are
little-endian. Layout of a frame (34 bytes for a version-1 measurement)::

    offset size field
    0      2    sync        0xB2 0x5A
    2      1    version     PROTOCOL_VERSION (1)
    3      1    type        FRAME_MEASUREMENT (1)
    4      2    seq         uint16 sequence counter, +1 per frame, wraps at 65536
    6      1    length      payload length n (>= 25 for type 1, <= MAX_PAYLOAD)
    7      n    payload     see PAYLOAD_V1
    7+n    2    crc         CRC-16/CCITT-FALSE over bytes [2, 7+n) (version .. payload)

Version-1 measurement payload (25 bytes)::

    uint32 timestamp_ms        board clock, ms since board power-up (wraps)
    uint16 ir_front_mv[4]      SHARP outputs front_0..front_3, mV (0xFFFF = not sampled)
    uint16 ir_lateral_mv[2]    lateral left, right, mV (0xFFFF = not sampled)
    uint16 chassis_raw[2]      chassis inclinometer x (nose-up) and y (left-up) axes, ADC counts
    uint16 front_raw           front-part inclinometer x axis (γ), ADC counts
    int16  servo_cdeg          stabilised IR support servo angle, 0.01 deg (0x8000 = unknown)
    uint8  flags               FLAG_* bits

Bytes beyond the 25 known ones (length > 25) are ignored: later revisions of version 1
may only append fields. A decoder never consumes more than one byte of a rejected
candidate frame before hunting for the next sync marker, so every valid frame that
follows garbage, a truncated frame or a corrupted one is recovered.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, fields, replace

from b2p2_core.protocols.crc import crc16_ccitt

SYNC = b"\xB2\x5A"
PROTOCOL_VERSION = 1
FRAME_MEASUREMENT = 1
BAUD_RATE = 115200
FRAME_RATE_HZ = 100.0
HEADER_SIZE = 7          # sync + version + type + seq + length
CRC_SIZE = 2
PAYLOAD_V1 = struct.Struct("<I4H2H2HHhB")
PAYLOAD_V1_SIZE = PAYLOAD_V1.size  # 25
MAX_PAYLOAD = 64
FRAME_SIZE = HEADER_SIZE + PAYLOAD_V1_SIZE + CRC_SIZE  # 34
MAX_FRAME_SIZE = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE
_HEADER = struct.Struct("<2sBBHB")

INVALID_MV = 0xFFFF       # channel not sampled / sensor absent
INVALID_SERVO = -0x8000   # servo angle unknown

FLAG_IR_STALE = 0x01              # IR values not refreshed since the previous frame
FLAG_CHASSIS_INCLINOMETER_FAULT = 0x02
FLAG_FRONT_INCLINOMETER_FAULT = 0x04
FLAG_SERVO_FAULT = 0x08
FLAG_ADC_SATURATED = 0x10         # at least one analog channel at the ADC rail
FLAG_SUPPLY_LOW = 0x20            # sensor supply below 4.5 V: IR readings unreliable
FLAG_IR_WARMUP = 0x40             # < 50 ms after IR power-up: readings not yet valid
FLAG_NAMES = {
    FLAG_IR_STALE: "ir_stale",
    FLAG_CHASSIS_INCLINOMETER_FAULT: "chassis_inclinometer_fault",
    FLAG_FRONT_INCLINOMETER_FAULT: "front_inclinometer_fault",
    FLAG_SERVO_FAULT: "servo_fault",
    FLAG_ADC_SATURATED: "adc_saturated",
    FLAG_SUPPLY_LOW: "supply_low",
    FLAG_IR_WARMUP: "ir_warmup",
}

SEQUENCE_MAX_GAP = 1000   # a larger forward jump is taken as a board restart, not a gap


@dataclass(frozen=True)
class SensorFrame:
    """One decoded (or to-be-encoded) measurement frame; raw wire units."""

    seq: int = 0
    timestamp_ms: int = 0
    ir_front_mv: tuple[int, int, int, int] = (INVALID_MV,) * 4  # type: ignore[assignment]
    ir_lateral_mv: tuple[int, int] = (INVALID_MV, INVALID_MV)
    chassis_raw: tuple[int, int] = (1024, 1024)
    front_raw: int = 1024
    servo_cdeg: int = 0
    flags: int = 0
    version: int = PROTOCOL_VERSION

    def with_(self, **changes: object) -> SensorFrame:
        """A copy with some fields changed (``dataclasses.replace``)."""
        return replace(self, **changes)  # type: ignore[arg-type]

    @property
    def servo_angle_rad(self) -> float:
        """Support servo angle in rad (NaN when the board reports it unknown)."""
        return math.nan if self.servo_cdeg == INVALID_SERVO else math.radians(self.servo_cdeg / 100.0)


def encode_frame(frame: SensorFrame) -> bytes:
    """Serialise ``frame`` (version 1, measurement); raises ValueError on out-of-range fields."""
    try:
        payload = PAYLOAD_V1.pack(frame.timestamp_ms & 0xFFFFFFFF, *frame.ir_front_mv, *frame.ir_lateral_mv,
                                  *frame.chassis_raw, frame.front_raw, frame.servo_cdeg, frame.flags)
    except struct.error as exc:
        raise ValueError(f"sensor frame field out of range: {exc}") from exc
    if len(frame.ir_front_mv) != 4 or len(frame.ir_lateral_mv) != 2 or len(frame.chassis_raw) != 2:
        raise ValueError("sensor frame: need 4 front, 2 lateral and 2 chassis values")
    body = _HEADER.pack(SYNC, frame.version & 0xFF, FRAME_MEASUREMENT, frame.seq & 0xFFFF, len(payload)) + payload
    return body + struct.pack("<H", crc16_ccitt(body[2:]))


class SensorFrameEncoder:
    """Board side: numbers frames and stamps them (the simulator's sensor board).

    ``encode(frame)`` overwrites ``seq`` with the running counter (wrapping at 65536) and,
    when ``timestamp_ms`` is None, the board clock with ``now_ms``.
    """

    def __init__(self, first_seq: int = 0) -> None:
        self.seq = first_seq & 0xFFFF

    def encode(self, frame: SensorFrame, now_ms: int | None = None) -> bytes:
        f = replace(frame, seq=self.seq, timestamp_ms=frame.timestamp_ms if now_ms is None else now_ms)
        self.seq = (self.seq + 1) & 0xFFFF
        return encode_frame(f)


@dataclass
class DecoderStats:
    """Counters of a :class:`FrameDecoder`; every rejection has exactly one reason."""

    frames_ok: int = 0
    checksum_errors: int = 0
    length_errors: int = 0      # truncated (another sync inside a bad-CRC frame) or length out of range
    version_errors: int = 0     # valid CRC, unknown protocol version
    type_errors: int = 0        # valid CRC, unknown frame type
    duplicates: int = 0         # same sequence number as the previous frame (dropped)
    sequence_gaps: int = 0      # frames missing according to the counter
    sequence_resets: int = 0    # counter jumped back / far ahead (board restart)
    bytes_received: int = 0
    bytes_discarded: int = 0    # bytes that were not part of an accepted frame
    overflows: int = 0          # times the bounded buffer dropped its oldest bytes
    last_version: int = 0

    @property
    def frames_rejected(self) -> int:
        return (self.checksum_errors + self.length_errors + self.version_errors + self.type_errors
                + self.duplicates)

    def as_dict(self) -> dict[str, int]:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["frames_rejected"] = self.frames_rejected
        return d


class FrameDecoder:
    """Incremental decoder with a bounded buffer: ``feed(bytes) -> [SensorFrame, ...]``.

    Never raises on any input. Hunts for the sync marker, checks the header, waits for the
    whole frame, checks the CRC, the version, the type and the length, then the sequence
    counter. A rejected candidate costs one byte: the hunt restarts at the next byte.
    """

    def __init__(self, max_buffer: int = 4096) -> None:
        if max_buffer < MAX_FRAME_SIZE:
            raise ValueError(f"max_buffer must hold one frame ({MAX_FRAME_SIZE} bytes)")
        self.max_buffer = max_buffer
        self.stats = DecoderStats()
        self._buf = bytearray()
        self._last_seq: int | None = None

    @property
    def pending(self) -> int:
        """Bytes held waiting for the rest of a frame."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget buffered bytes and the sequence history (after a reconnect); counters kept.

        A partial frame still in the buffer is counted as a length (truncation) error.
        """
        if self._buf:
            if self._buf.startswith(SYNC):
                self.stats.length_errors += 1
            self.stats.bytes_discarded += len(self._buf)
        self._buf.clear()
        self._last_seq = None

    def feed(self, data: bytes | bytearray | memoryview) -> list[SensorFrame]:
        out: list[SensorFrame] = []
        data = bytes(data)
        self.stats.bytes_received += len(data)
        step = self.max_buffer - MAX_FRAME_SIZE
        for i in range(0, len(data), step):
            self._buf += data[i:i + step]
            self._process(out)
            if len(self._buf) > self.max_buffer:  # cannot happen after _process; kept as a guard
                drop = len(self._buf) - self.max_buffer
                del self._buf[:drop]
                self.stats.bytes_discarded += drop
                self.stats.overflows += 1
        return out

    def _discard(self, n: int) -> None:
        del self._buf[:n]
        self.stats.bytes_discarded += n

    def _process(self, out: list[SensorFrame]) -> None:
        buf = self._buf
        st = self.stats
        while True:
            start = buf.find(SYNC)
            if start < 0:
                # keep a trailing first sync byte: the marker may straddle two reads
                keep = 1 if buf.endswith(SYNC[:1]) else 0
                self._discard(len(buf) - keep)
                return
            if start:
                self._discard(start)
            if len(buf) < HEADER_SIZE:
                return
            _, version, ftype, seq, length = _HEADER.unpack_from(buf, 0)
            if length > MAX_PAYLOAD:
                st.length_errors += 1
                self._discard(1)
                continue
            total = HEADER_SIZE + length + CRC_SIZE
            if len(buf) < total:
                return
            (crc,) = struct.unpack_from("<H", buf, total - CRC_SIZE)
            if crc16_ccitt(memoryview(buf)[2:total - CRC_SIZE]) != crc:
                if buf.find(SYNC, 1, total) > 0:
                    st.length_errors += 1   # a new frame began inside: this one was truncated
                else:
                    st.checksum_errors += 1
                self._discard(1)
                continue
            if version != PROTOCOL_VERSION:
                st.version_errors += 1
                self._discard(total)
                continue
            if ftype != FRAME_MEASUREMENT:
                st.type_errors += 1
                self._discard(total)
                continue
            if length < PAYLOAD_V1_SIZE:
                st.length_errors += 1
                self._discard(total)
                continue
            v = PAYLOAD_V1.unpack_from(buf, HEADER_SIZE)
            del buf[:total]
            if self._last_seq is not None:
                delta = (seq - self._last_seq) & 0xFFFF
                if delta == 0:
                    st.duplicates += 1
                    st.bytes_discarded += total
                    continue
                if delta <= SEQUENCE_MAX_GAP:
                    st.sequence_gaps += delta - 1
                else:
                    st.sequence_resets += 1
            self._last_seq = seq
            st.frames_ok += 1
            st.last_version = version
            out.append(SensorFrame(seq=seq, timestamp_ms=v[0], ir_front_mv=tuple(v[1:5]),  # type: ignore[arg-type]
                                   ir_lateral_mv=(v[5], v[6]), chassis_raw=(v[7], v[8]), front_raw=v[9],
                                   servo_cdeg=v[10], flags=v[11], version=version))
