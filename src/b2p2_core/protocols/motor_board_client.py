"""The host side of the motor boards' AT protocol (:mod:`.motor_board`): one command at a
time, its reply awaited, retried on timeout; as steps so that one thread can serve several
boards. Times in s from the client's clock.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Protocol, TypeVar

from .motor_board import (
    ERROR_NAMES,
    LineSplitter,
    ProtocolError,
    Reply,
    find_replies,
    format_command,
    parse_reply,
)

T = TypeVar("T")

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
