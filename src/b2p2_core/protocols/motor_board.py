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
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Protocol, TypeVar

T = TypeVar("T")

BAUD_RATE = 115200
PROTOCOL_VERSION = 1
FIRMWARE_VERSION = "1.0"
MAX_LINE = 80                 # bytes, longer lines are rejected (bounded buffers)
REPLY_TIMEOUT_S = 0.02        # nominal board reply time budget

MODE_DISABLED, MODE_VELOCITY, MODE_POSITION, MODE_HOLD = 0, 1, 2, 3

FAULT_NONE = 0
FAULT_OVERCURRENT = 1
FAULT_OVERTEMPERATURE = 2
FAULT_UNDERVOLTAGE = 4
FAULT_ENCODER = 8
FAULT_LIMIT_SWITCH = 16
FAULT_COMMUNICATION = 32
FAULT_DERAILED = 64
FAULT_NAMES = {FAULT_OVERCURRENT: "overcurrent", FAULT_OVERTEMPERATURE: "overtemperature",
               FAULT_UNDERVOLTAGE: "undervoltage", FAULT_ENCODER: "encoder", FAULT_LIMIT_SWITCH: "limit_switch",
               FAULT_COMMUNICATION: "communication", FAULT_DERAILED: "derailed"}

ERR_UNKNOWN_COMMAND = 1
ERR_BAD_ARGUMENT = 2
ERR_OUT_OF_RANGE = 3
ERR_NOT_ENABLED = 4
ERR_FAULT = 5
ERR_CHECKSUM = 6
ERR_LINE_TOO_LONG = 7
ERROR_NAMES = {ERR_UNKNOWN_COMMAND: "unknown command", ERR_BAD_ARGUMENT: "bad argument",
               ERR_OUT_OF_RANGE: "out of range", ERR_NOT_ENABLED: "not enabled", ERR_FAULT: "fault latched",
               ERR_CHECKSUM: "checksum error", ERR_LINE_TOO_LONG: "line too long"}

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


# ----------------------------------------------------------------------------- board side

@dataclass
class BoardState:
    """What one emulated board knows. The simulator writes the measured fields
    (position, velocity, current_ma, temperature_dc, faults) and reads the commanded
    ones (enabled, mode, setpoint, velocity_limit). Counts, counts/s."""

    name: str
    enabled: bool = False
    mode: int = MODE_DISABLED
    setpoint: int = 0             # counts/s (velocity) or counts (position)
    velocity_limit: int = 0       # counts/s for position mode, 0 = board's own
    position: int = 0
    velocity: int = 0
    current_ma: int | None = None
    temperature_dc: int | None = None
    faults: int = 0
    watchdog_ms: int = 0
    last_command_time: float = 0.0
    commands: int = 0
    rejected: int = 0


class MotorBoardEmulator:
    """Server side of the AT protocol: ``feed(bytes) -> reply bytes`` for one board.

    The simulator owns one per motor, writes the measured fields of ``state`` and reads
    its commanded fields; ``check_watchdog(now)`` applies the board's command watchdog.
    ``clock`` gives the time in s (time.monotonic by default; pass the sim clock).
    ``require_checksum=False`` accepts hand-typed lines without ``*HH``.
    """

    def __init__(self, name: str, firmware: str = FIRMWARE_VERSION, require_checksum: bool = True,
                 clock: Callable[[], float] = time.monotonic, max_velocity: int = INT32_MAX) -> None:
        self.state = BoardState(name=name)
        self.firmware = firmware
        self.require_checksum = require_checksum
        self.clock = clock
        self.max_velocity = max_velocity
        self._lines = LineSplitter()
        self.state.last_command_time = clock()

    def feed(self, data: bytes) -> bytes:
        out = b"".join(self.handle_line(line) for line in self._lines.feed(data))
        while self._lines.overlong:
            self._lines.overlong -= 1
            self.state.rejected += 1
            out += self._err("?", ERR_LINE_TOO_LONG)
        return out

    def check_watchdog(self, now: float | None = None) -> bool:
        """Apply the watchdog; True when it has just expired (board now holds, fault latched)."""
        s = self.state
        now = self.clock() if now is None else now
        if s.watchdog_ms > 0 and s.mode in (MODE_VELOCITY, MODE_POSITION) and \
                now - s.last_command_time > s.watchdog_ms / 1000.0:
            s.mode = MODE_HOLD
            s.setpoint = 0
            s.faults |= FAULT_COMMUNICATION
            return True
        return False

    def _reply(self, body: str) -> bytes:
        return seal(body, b"\r\n")

    def _err(self, cmd: str, code: int) -> bytes:
        return self._reply(f"+ERR:{cmd},{code}")

    def _short(self, kw: str) -> bytes:
        s = self.state
        return self._reply(f"+{kw}:{s.position},{s.velocity},{s.faults:X}")

    def handle_line(self, line: bytes) -> bytes:
        """Answer one command line (terminator optional)."""
        s = self.state
        try:
            text = unseal(line, self.require_checksum)
        except ProtocolError as exc:
            s.rejected += 1
            return self._err("?", ERR_CHECKSUM if "checksum" in str(exc) else ERR_BAD_ARGUMENT)
        if not text.upper().startswith("AT"):
            s.rejected += 1
            return self._err("?", ERR_UNKNOWN_COMMAND)
        rest = text[2:]
        s.commands += 1
        s.last_command_time = self.clock()
        if rest == "":
            return self._reply("OK")
        if rest == "I":
            return self._reply(f"+ID:{s.name},{self.firmware}")
        m = re.fullmatch(r"\+([A-Z]+)(\?|=(.*))?", rest)
        if not m:
            s.rejected += 1
            return self._err("?", ERR_UNKNOWN_COMMAND)
        cmd, query, argtext = m.group(1), m.group(2) == "?", m.group(3)
        args: list[int] = []
        if argtext is not None:
            try:
                args = [int(a) for a in argtext.split(",")]
            except ValueError:
                s.rejected += 1
                return self._err(cmd, ERR_BAD_ARGUMENT)
        handler = {("EN", False): self._en, ("VEL", False): self._vel, ("POS", False): self._pos,
                   ("HOLD", False): self._hold, ("ENC", True): self._enc, ("FLT", True): self._flt,
                   ("CLR", False): self._clr, ("STA", True): self._sta, ("WDT", False): self._wdt}.get((cmd, query))
        if handler is None:
            s.rejected += 1
            return self._err(cmd, ERR_UNKNOWN_COMMAND)
        code, reply = handler(args)
        if code:
            s.rejected += 1
            return self._err(cmd, code)
        return reply

    def _en(self, a: list[int]) -> tuple[int, bytes]:
        if len(a) != 1 or a[0] not in (0, 1):
            return ERR_BAD_ARGUMENT, b""
        s = self.state
        s.enabled = bool(a[0])
        if s.enabled:
            if s.mode == MODE_DISABLED:
                s.mode, s.setpoint = MODE_HOLD, s.position
        else:
            s.mode, s.setpoint = MODE_DISABLED, 0
        return 0, self._short("EN")

    def _active_ok(self) -> int:
        s = self.state
        if not s.enabled:
            return ERR_NOT_ENABLED
        if s.faults:
            return ERR_FAULT
        return 0

    def _vel(self, a: list[int]) -> tuple[int, bytes]:
        if len(a) != 1:
            return ERR_BAD_ARGUMENT, b""
        if abs(a[0]) > self.max_velocity:
            return ERR_OUT_OF_RANGE, b""
        err = self._active_ok()
        if err:
            return err, b""
        s = self.state
        s.mode, s.setpoint, s.velocity_limit = MODE_VELOCITY, a[0], 0
        return 0, self._short("VEL")

    def _pos(self, a: list[int]) -> tuple[int, bytes]:
        if len(a) not in (1, 2) or (len(a) == 2 and not 0 <= a[1] <= self.max_velocity):
            return (ERR_BAD_ARGUMENT if len(a) not in (1, 2) else ERR_OUT_OF_RANGE), b""
        if abs(a[0]) > INT32_MAX:
            return ERR_OUT_OF_RANGE, b""
        err = self._active_ok()
        if err:
            return err, b""
        s = self.state
        s.mode, s.setpoint, s.velocity_limit = MODE_POSITION, a[0], (a[1] if len(a) == 2 else 0)
        return 0, self._short("POS")

    def _hold(self, a: list[int]) -> tuple[int, bytes]:
        if a:
            return ERR_BAD_ARGUMENT, b""
        s = self.state
        if not s.enabled:
            return ERR_NOT_ENABLED, b""
        s.mode, s.setpoint = MODE_HOLD, s.position
        return 0, self._short("HOLD")

    def _enc(self, a: list[int]) -> tuple[int, bytes]:
        s = self.state
        return 0, self._reply(f"+ENC:{s.position},{s.velocity}")

    def _flt(self, a: list[int]) -> tuple[int, bytes]:
        return 0, self._reply(f"+FLT:{self.state.faults:X}")

    def _clr(self, a: list[int]) -> tuple[int, bytes]:
        if a:
            return ERR_BAD_ARGUMENT, b""
        # Only latched faults clear; a condition still present (set again by the
        # simulator on its next update) comes back.
        self.state.faults = 0
        return 0, self._reply(f"+CLR:{self.state.faults:X}")

    def _sta(self, a: list[int]) -> tuple[int, bytes]:
        s = self.state
        cur = "NA" if s.current_ma is None else str(int(s.current_ma))
        tmp = "NA" if s.temperature_dc is None else str(int(s.temperature_dc))
        return 0, self._reply(f"+STA:{int(s.enabled)},{s.mode},{s.position},{s.velocity},{cur},{tmp},{s.faults:X}")

    def _wdt(self, a: list[int]) -> tuple[int, bytes]:
        if len(a) != 1 or not 0 <= a[0] <= 60000:
            return ERR_OUT_OF_RANGE, b""
        self.state.watchdog_ms = a[0]
        return 0, self._reply(f"+WDT:{a[0]}")


# ----------------------------------------------------------------------------- host side

#: A board exchange as a generator: it yields the time (s, its client's clock) until which it
#: waits for bytes and is sent what came by then (b"" if nothing: it then looks at its own
#: deadline); it returns its result. :func:`run_steps` runs one blocking; the motor driver
#: runs all its boards' in one thread (b2p2_core.protocols.motor_bus).
Steps = Generator[float, bytes, T]


def run_steps(steps: Steps[T], read: Callable[[], bytes]) -> T:
    """Run ``steps`` to its end, each wait served by ``read()`` (which waits a short timeout)."""
    try:
        next(steps)
        while True:
            steps.send(read())
    except StopIteration as done:
        return done.value


class Transport(Protocol):
    """What the client needs of a serial port (pyserial's Serial fits)."""

    def write(self, data: bytes) -> int | None: ...
    def read(self, size: int = 1) -> bytes: ...
    def reset_input_buffer(self) -> None: ...


class BoardTimeout(Exception):
    """No valid reply to a command within the timeout, after every retry."""


class BoardError(Exception):
    """The board answered ``+ERR``."""

    def __init__(self, command: str, code: int) -> None:
        super().__init__(f"{command}: error {code} ({ERROR_NAMES.get(code, 'unknown')})")
        self.command = command
        self.code = code


@dataclass
class ClientStats:
    commands: int = 0
    timeouts: int = 0      # attempts that got no matching reply in time
    retries: int = 0       # commands re-sent
    errors: int = 0        # lines rejected (malformed, checksum, garbage, +ERR)
    stale: int = 0         # well-formed replies to another command (late), skipped
    recovered: int = 0     # valid replies dug out of a damaged line (garbage glued to them)
    overlong: int = 0      # lines longer than MAX_LINE (cut to their tail)


class MotorBoardClient:
    """Host side: send one command, wait for its reply, retry on timeout.

    ``transport.read`` must return within its own (short) timeout. A reply matches a
    command when its keyword is the command's (``ERR`` naming it, or ``OK`` for ``AT``).
    Every line that is not a valid reply is counted in ``stats.errors`` and searched for a
    valid reply glued to garbage (:func:`find_replies`, ``stats.recovered``); after
    ``+ERR:?`` (the board could not read a line, maybe our command) the reply is awaited a
    short grace only (timeout / 5, >= 5 ms), then the command re-sent; late replies to other commands are skipped
    (``stats.stale``). The line buffer is bounded (MAX_LINE).
    """

    def __init__(self, transport: Transport, timeout: float = 0.05, retries: int = 2,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.transport = transport
        self.timeout = timeout
        self.retries = retries
        self.clock = clock
        self.stats = ClientStats()
        self._lines = LineSplitter(keep_tail=True)

    @staticmethod
    def _keyword(name: str) -> str:
        if name == "":
            return "OK"
        if name == "I":
            return "ID"
        return name.lstrip("+").rstrip("?")

    def command(self, name: str, *args: int) -> Reply:
        """Send ``AT<name>[=args]``; returns the matching Reply. Raises BoardTimeout, BoardError."""
        return run_steps(self.command_steps(name, *args), lambda: self.transport.read(256))

    def command_steps(self, name: str, *args: int) -> Steps[Reply]:
        """:meth:`command` as steps (see :data:`Steps`): a driver can run several boards' at once."""
        want = self._keyword(name)
        line = format_command(name, *args)
        self.stats.commands += 1
        for attempt in range(self.retries + 1):
            if attempt:
                self.stats.retries += 1
                try:
                    self.transport.reset_input_buffer()
                except Exception:  # noqa: BLE001 - a vanished port shows at write
                    pass
                if self._lines.pending:
                    self.stats.errors += 1      # an unfinished line (garbage) dropped
                self._lines.reset()
            self.transport.write(line)
            deadline = self.clock() + self.timeout
            while self.clock() < deadline:
                data = yield deadline
                if not data:
                    continue
                lines = self._lines.feed(data)
                self.stats.overlong, self._lines.overlong = self.stats.overlong + self._lines.overlong, 0
                for raw in lines:
                    for r in self._replies(raw):
                        if r.is_error and r.error_command == "?":
                            # the board could not read a line: noise before our command (its
                            # reply follows at once, in order) or our command itself (nothing
                            # follows): wait a short grace, then re-send without the full timeout
                            self.stats.errors += 1
                            deadline = min(deadline, self.clock() + max(0.005, self.timeout / 5))
                        elif r.is_error and r.error_command == want:
                            self.stats.errors += 1
                            raise BoardError(want, r.error_code)
                        elif r.keyword == want:
                            return r
                        else:
                            self.stats.stale += 1
            self.stats.timeouts += 1
        raise BoardTimeout(f"AT{name}: no reply after {self.retries + 1} attempts")

    def _replies(self, raw: bytes) -> list[Reply]:
        """The reply in line ``raw``; a damaged line is counted and searched for one."""
        try:
            return [parse_reply(raw)]
        except ProtocolError:
            self.stats.errors += 1
        found = find_replies(raw)
        self.stats.recovered += len(found)
        return found
