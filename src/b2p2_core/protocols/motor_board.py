"""The motor power boards' AT command set over RS232 (protocol version 1).

One board per motor, each on its own RS232 port (the PC104 has 8 serial ports), 115200
baud 8N1. ASCII lines; a command is ``AT<body>*HH\\r`` and a reply ``<body>*HH\\r\\n``,
``HH`` = two upper-case hex digits, the XOR of every byte before the ``*`` (NMEA style).
One command is outstanding at a time; every reply names its command, so a late reply
is recognised. Every command is idempotent (absolute set-points), so re-sending after a
timeout is safe. Integers only on the wire: positions in encoder counts, velocities in
counts/s, current in mA, temperature in 0.1 degC.

Commands (``<pos>,<vel>,<flt>`` = the *short status*: encoder count, counts/s, fault bits
in hex, sampled when the command was applied)::

    AT                     -> OK
    ATI                    -> +ID:<joint name>,<firmware version>
    AT+EN=<0|1>            -> +EN:<pos>,<vel>,<flt>       power stage off / on
    AT+VEL=<counts/s>      -> +VEL:<pos>,<vel>,<flt>      velocity mode set-point
    AT+POS=<counts>[,<vmax counts/s>] -> +POS:<pos>,<vel>,<flt>   position mode set-point
    AT+HOLD                -> +HOLD:<pos>,<vel>,<flt>     hold the current position
    AT+ENC?                -> +ENC:<pos>,<vel>
    AT+FLT?                -> +FLT:<flt>
    AT+CLR                 -> +CLR:<flt>                  clear latched faults (returns what is left)
    AT+STA?                -> +STA:<en>,<mode>,<pos>,<vel>,<mA|NA>,<0.1degC|NA>,<flt>
    AT+WDT=<ms>            -> +WDT:<ms>                   command watchdog, 0 = off
    errors                 -> +ERR:<CMD>,<code>           ERR_* codes (``?`` when unknown)

Modes (``<mode>``) are MotorCommand.MODE_*: 0 disabled, 1 velocity, 2 position, 3 hold.
Fault bits are MotorStatus.FAULT_*. When the watchdog expires (no command for ``ms``)
the board holds (velocity 0) and latches FAULT_COMMUNICATION until AT+CLR. A latched
fault refuses AT+VEL/AT+POS with ERR_FAULT; AT+EN=0, AT+HOLD and queries always work.

This module is the wire format; the host side is :mod:`.motor_board_client`, the board
side :mod:`.motor_board_emulator`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

BAUD_RATE = 115200
PROTOCOL_VERSION = 1
FIRMWARE_VERSION = "1.0"
MAX_LINE = 80                 # bytes, longer lines are rejected (bounded buffers)
REPLY_TIMEOUT_S = 0.02        # nominal board reply time budget

MODE_DISABLED, MODE_VELOCITY, MODE_POSITION, MODE_HOLD = 0, 1, 2, 3

FAULT_NONE = 0
# The fault bits (a board's fault word ORs those latched) with their names in status replies.
FAULT_NAMES = {1: "overcurrent", 2: "overtemperature", 4: "undervoltage", 8: "encoder", 16: "limit_switch",
               32: "communication", 64: "derailed"}
(FAULT_OVERCURRENT, FAULT_OVERTEMPERATURE, FAULT_UNDERVOLTAGE, FAULT_ENCODER, FAULT_LIMIT_SWITCH,
 FAULT_COMMUNICATION, FAULT_DERAILED) = FAULT_NAMES

# The error codes of an ERR reply with their texts.
ERROR_NAMES = {1: "unknown command", 2: "bad argument", 3: "out of range", 4: "not enabled", 5: "fault latched",
               6: "checksum error", 7: "line too long"}
(ERR_UNKNOWN_COMMAND, ERR_BAD_ARGUMENT, ERR_OUT_OF_RANGE, ERR_NOT_ENABLED, ERR_FAULT, ERR_CHECKSUM,
 ERR_LINE_TOO_LONG) = ERROR_NAMES

INT32_MAX = 2**31 - 1

# Encoder counts per SI unit (chosen, see serial_protocols.md): the driver and the
# simulator must agree. Tracks: counts per metre of belt travel (2000 counts/rev
# quadrature encoder x 50:1 gearbox on a 0.06 m radius pulley); front joint: counts per
# rad (2000 x 200:1); elongation: counts per metre (2000 counts/rev on a 2 mm lead screw).
DEFAULT_COUNTS_PER_UNIT: dict[str, float] = {
    "left_track_joint": 2000 * 50 / (2 * math.pi * 0.06),
    "right_track_joint": 2000 * 50 / (2 * math.pi * 0.06),
    "front_joint": 2000 * 200 / (2 * math.pi),
    "elongation_joint": 2000 / 0.002,
}
JOINT_NAMES = tuple(DEFAULT_COUNTS_PER_UNIT)


class ProtocolError(ValueError):
    """A malformed line (bad framing, checksum, syntax)."""


def checksum(body: bytes) -> int:
    """XOR of the bytes of ``body``."""
    c = 0
    for b in body:
        c ^= b
    return c


def seal(body: str, terminator: bytes) -> bytes:
    raw = body.encode("ascii")
    return raw + b"*%02X" % checksum(raw) + terminator


def format_command(name: str, *args: int | str) -> bytes:
    """``format_command("+VEL", 1200)`` -> ``b"AT+VEL=1200*HH\\r"``; ``("+ENC?")``; ``("")`` = AT."""
    body = "AT" + name + ("=" + ",".join(str(a) for a in args) if args else "")
    return seal(body, b"\r")


def unseal(line: bytes, require_checksum: bool = True) -> str:
    """Strip terminators and check the ``*HH`` suffix; returns the body (str)."""
    line = line.strip(b"\r\n ")
    if len(line) > MAX_LINE:
        raise ProtocolError("line too long")
    star = line.rfind(b"*")
    if star < 0:
        if require_checksum:
            raise ProtocolError("missing checksum")
        body = line
    else:
        body, tail = line[:star], line[star + 1:]
        try:
            if len(tail) != 2 or int(tail, 16) != checksum(body):
                raise ProtocolError("checksum mismatch")
        except ValueError as exc:
            raise ProtocolError("bad checksum field") from exc
    try:
        text = body.decode("ascii")
    except UnicodeDecodeError as exc:
        raise ProtocolError("non-ASCII bytes") from exc
    if not text.isprintable():
        raise ProtocolError("control characters")
    return text


@dataclass(frozen=True)
class Reply:
    """A parsed board reply: ``keyword`` (``OK``, ``ID``, ``VEL``, ..., ``ERR``) and its fields."""

    keyword: str
    fields: tuple[str, ...] = ()

    @property
    def is_error(self) -> bool:
        return self.keyword == "ERR"

    @property
    def error_command(self) -> str:
        return self.fields[0] if self.is_error and self.fields else ""

    @property
    def error_code(self) -> int:
        try:
            return int(self.fields[1]) if self.is_error and len(self.fields) > 1 else 0
        except ValueError:
            return 0


# fields: numbers (decimal, hex), NA, joint names, firmware versions, '?': never '+', ':' or '*'.
# Strict on purpose: the XOR checksum cannot see two identical fragments glued into one
# line (they cancel), e.g. "+FLT:" + "+FLT:" + "+ERR:?,1*HH" checks out as a whole.
_REPLY_RE = re.compile(r"^\+([A-Z]+):([A-Za-z0-9_.,?-]*)$")


def parse_reply(line: bytes) -> Reply:
    """Parse one reply line (with or without its terminator). Raises ProtocolError."""
    text = unseal(line)
    if text == "OK":
        return Reply("OK")
    m = _REPLY_RE.match(text)
    if not m:
        raise ProtocolError(f"not a reply: {text[:20]!r}")
    return Reply(m.group(1), tuple(m.group(2).split(",")) if m.group(2) else ())


@dataclass(frozen=True)
class ShortStatus:
    """The ``<pos>,<vel>,<flt>`` of action replies; counts, counts/s, fault bits."""

    position: int
    velocity: int
    faults: int

    @staticmethod
    def from_reply(r: Reply) -> ShortStatus:
        if len(r.fields) != 3:
            raise ProtocolError(f"+{r.keyword}: need 3 fields")
        try:
            return ShortStatus(int(r.fields[0]), int(r.fields[1]), int(r.fields[2], 16))
        except ValueError as exc:
            raise ProtocolError(f"+{r.keyword}: bad number") from exc


@dataclass(frozen=True)
class FullStatus:
    """``+STA`` reply: enabled, mode, counts, counts/s, mA (None), 0.1 degC (None), faults."""

    enabled: bool
    mode: int
    position: int
    velocity: int
    current_ma: int | None
    temperature_dc: int | None
    faults: int

    @staticmethod
    def from_reply(r: Reply) -> FullStatus:
        if r.keyword != "STA" or len(r.fields) != 7:
            raise ProtocolError("+STA: need 7 fields")
        f = r.fields
        try:
            opt = [None if x == "NA" else int(x) for x in f[4:6]]
            en, mode = int(f[0]), int(f[1])
            if en not in (0, 1) or not 0 <= mode <= 3:
                raise ProtocolError("+STA: enable/mode out of range")
            return FullStatus(bool(en), mode, int(f[2]), int(f[3]), opt[0], opt[1], int(f[6], 16))
        except ValueError as exc:
            raise ProtocolError("+STA: bad number") from exc


class LineSplitter:
    """Incremental, bounded line splitter (``\\r`` and/or ``\\n`` terminated).

    ``feed(bytes) -> [line, ...]``; a line longer than ``max_line`` is counted in
    ``overlong`` and either dropped whole (the board side: it answers ERR_LINE_TOO_LONG)
    or, with ``keep_tail=True`` (the host side), cut to its last ``max_line`` bytes: a
    reply glued to the end of a long run of garbage (a wrong baud rate, noise without any
    terminator) is still found there. The buffer never holds more than ``max_line`` bytes
    between calls.
    """

    def __init__(self, max_line: int = MAX_LINE, keep_tail: bool = False) -> None:
        self.max_line = max_line
        self.keep_tail = keep_tail
        self._buf = bytearray()
        self._skipping = False
        self._cut = False
        self.overlong = 0

    @property
    def pending(self) -> int:
        """Bytes of the unfinished line held."""
        return len(self._buf)

    def reset(self) -> None:
        self._buf.clear()
        self._skipping = False
        self._cut = False

    def feed(self, data: bytes) -> list[bytes]:
        out: list[bytes] = []
        for chunk in re.split(rb"([\r\n])", bytes(data)):
            if chunk in (b"\r", b"\n"):
                if self._buf and not self._skipping:
                    out.append(bytes(self._buf))
                self._buf.clear()
                self._skipping = False
                self._cut = False
            elif chunk and not self._skipping:
                self._buf += chunk
                if len(self._buf) > self.max_line:
                    if not self._cut:
                        self.overlong += 1
                    if self.keep_tail:
                        del self._buf[:-self.max_line]
                        self._cut = True
                    else:
                        self._buf.clear()
                        self._skipping = True
        return out


# one reply inside a damaged line: '+' never occurs in a reply body, '*' only before the checksum
_EMBEDDED_RE = re.compile(rb"(?=(\+[A-Z]+:[\x20-\x29\x2c-\x7e]*|OK)\*([0-9A-F]{2}))")


def find_replies(line: bytes) -> list[Reply]:
    """The well-sealed replies embedded in a damaged ``line`` (garbage glued before or after a
    reply when a terminator was lost), left to right; overlapping candidates: the first wins.
    Each must pass the same checks as :func:`parse_reply` (checksum, syntax)."""
    out: list[Reply] = []
    end = -1
    for m in _EMBEDDED_RE.finditer(line):
        start = m.start()
        if start < end:
            continue
        cand = m.group(1) + b"*" + m.group(2)
        try:
            out.append(parse_reply(cand))
        except ProtocolError:
            continue
        end = start + len(cand)
    return out
