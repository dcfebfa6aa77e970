"""The board side of the motor boards' AT protocol (:mod:`.motor_board`): one emulated board,
for the simulator and the tests. Positions in encoder counts, velocities in counts/s,
times in s from the emulator's clock.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from dataclasses import dataclass

from .motor_board import (
    ERR_BAD_ARGUMENT,
    ERR_CHECKSUM,
    ERR_FAULT,
    ERR_LINE_TOO_LONG,
    ERR_NOT_ENABLED,
    ERR_OUT_OF_RANGE,
    ERR_UNKNOWN_COMMAND,
    FAULT_COMMUNICATION,
    FIRMWARE_VERSION,
    INT32_MAX,
    MODE_DISABLED,
    MODE_HOLD,
    MODE_POSITION,
    MODE_VELOCITY,
    LineSplitter,
    ProtocolError,
    seal,
    unseal,
)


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
