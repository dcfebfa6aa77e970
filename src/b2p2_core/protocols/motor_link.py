"""Host side of one motor board: SI set-points -> AT commands -> SI feedback (no ROS).

``MotorChannel`` owns a :class:`SerialLink` and a :class:`MotorBoardClient` for one
joint. ``cycle(command)`` is called at the control rate by the driver's thread for that
board: it (re)connects and initialises the board (ATI check, watchdog, fault clear),
sends the set-point of the current :class:`JointCommand` and records the feedback.
Units: tracks m and m/s of belt, front_joint rad and rad/s, elongation_joint m and m/s.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from b2p2_core.protocols import motor_board as mb
from b2p2_core.protocols.motor_board_client import BoardError, BoardTimeout, MotorBoardClient, Steps, run_steps
from b2p2_core.protocols.serial_link import SerialLink


@dataclass(frozen=True)
class JointCommand:
    mode: int = mb.MODE_DISABLED
    setpoint: float = 0.0             # SI
    velocity_limit: float = 0.0       # SI, position mode


@dataclass
class JointFeedback:
    """Latest state of one board, SI. ``stamp`` = monotonic time of the reply (0: never)."""

    name: str
    connected: bool = False
    enabled: bool = False
    mode: int = mb.MODE_DISABLED
    position: float = math.nan
    velocity: float = math.nan
    current: float = math.nan          # A
    temperature: float = math.nan      # degC
    faults: int = 0
    stamp: float = 0.0
    last_error: str = ""


class MotorChannel:
    def __init__(self, name: str, port: str, counts_per_unit: float | None = None, baud_rate: int = mb.BAUD_RATE,
                 reply_timeout: float = 0.05, retries: int = 2, board_watchdog_ms: int = 250,
                 status_period: float = 0.1, reconnect_period: float = 0.5, check_identity: bool = True,
                 clock: Callable[[], float] = time.monotonic, lost_after: int = 2) -> None:
        self.name = name
        self.k = float(counts_per_unit or mb.DEFAULT_COUNTS_PER_UNIT[name])
        if not (math.isfinite(self.k) and self.k > 0):
            raise ValueError(f"{name}: counts_per_unit must be > 0")
        self.link = SerialLink(port, baud_rate, read_timeout=0.005, reconnect_period=reconnect_period, clock=clock)
        self.client = MotorBoardClient(self.link, timeout=reply_timeout, retries=retries, clock=clock)
        self.board_watchdog_ms = board_watchdog_ms
        self.status_period = status_period
        self.check_identity = check_identity
        self.clock = clock
        self.fb = JointFeedback(name)
        self.lock = threading.Lock()
        self._initialised = False
        self._next_status = 0.0
        self._sent: tuple[int, int, int] | None = None
        self.consecutive_failures = 0
        self.lost_after = max(1, lost_after)
        self.board_errors = 0          # +ERR replies and identity mismatches
        self.malformed_replies = 0     # sealed replies whose fields do not parse
        self.internal_errors = 0       # unexpected exceptions caught by cycle()
        self.watchdog_recoveries = 0   # board command-watchdog faults cleared once commands flowed again

    # -- conversions --------------------------------------------------------------
    def to_counts(self, x: float) -> int:
        v = round(x * self.k)
        return max(-mb.INT32_MAX, min(mb.INT32_MAX, v))

    def from_counts(self, c: int) -> float:
        return c / self.k

    # -- one control cycle -------------------------------------------------------
    def _mark_lost(self, why: str) -> None:
        self._initialised = False
        with self.lock:
            self.fb.connected = False
            self.fb.last_error = why
            self.fb.faults |= mb.FAULT_COMMUNICATION

    def _initialise(self) -> Steps[None]:
        if self.check_identity:
            r = yield from self.client.command_steps("I")
            if not r.fields or r.fields[0] != self.name:
                raise RuntimeError(
                    f"board on {self.link.port} says it drives {r.fields[0] if r.fields else '?'!r}, not {self.name!r}")
        yield from self.client.command_steps("+WDT", self.board_watchdog_ms)
        yield from self.client.command_steps("+CLR")
        self._initialised = True
        self._sent = None

    def _apply_short(self, st: mb.ShortStatus) -> None:
        with self.lock:
            self.fb.position = self.from_counts(st.position)
            self.fb.velocity = self.from_counts(st.velocity)
            self.fb.faults = st.faults
            self.fb.stamp = self.clock()
            self.fb.connected = True

    def cycle(self, cmd: JointCommand) -> None:
        """Connect if needed, send ``cmd``, read feedback, waiting for the board's replies.
        Never raises (a bug in here is counted in ``internal_errors``, the board
        re-initialised and the cycle ends)."""
        run_steps(self.cycle_steps(cmd), lambda: self.link.read(256))

    def cycle_steps(self, cmd: JointCommand) -> Steps[None]:
        """:meth:`cycle` as steps (motor_board_client.Steps), to run several boards' in one thread."""
        try:
            yield from self._cycle(cmd)
        except Exception as exc:  # noqa: BLE001 - the board's thread must survive anything
            self.internal_errors += 1
            self._mark_lost(f"internal error: {exc!r}")

    def _cycle(self, cmd: JointCommand) -> Steps[None]:
        if not self.link.ensure_open():
            self._mark_lost(self.link.last_error or "port closed")
            return
        if self.link.target_changed():
            self.link.close("device path changed")
            self._mark_lost("device path changed")
            return
        try:
            if not self._initialised:
                yield from self._initialise()
            yield from self._send(cmd)
            yield from self._recover_from_watchdog()
            now = self.clock()
            if now >= self._next_status:
                self._next_status = now + self.status_period
                st = mb.FullStatus.from_reply((yield from self.client.command_steps("+STA?")))
                with self.lock:
                    self.fb.enabled, self.fb.mode = st.enabled, st.mode
                    self.fb.current = math.nan if st.current_ma is None else st.current_ma / 1000.0
                    self.fb.temperature = math.nan if st.temperature_dc is None else st.temperature_dc / 10.0
                    self.fb.faults = st.faults
            self.consecutive_failures = 0
            with self.lock:
                self.fb.last_error = ""
        except BoardTimeout as exc:
            # one missed cycle (after the retries) is counted and reported in last_error;
            # the board is declared lost from `lost_after` missed cycles in a row, and
            # its port re-opened one cycle later
            self.consecutive_failures += 1
            with self.lock:
                self.fb.last_error = str(exc)
            if self.consecutive_failures >= self.lost_after or not self._initialised:
                self._mark_lost(str(exc))
            if self.consecutive_failures >= self.lost_after + 1:
                self.link.close("no reply")
        except BoardError as exc:
            self.board_errors += 1
            with self.lock:
                self.fb.last_error = str(exc)
            if exc.code == mb.ERR_FAULT:
                self._sent = None
            yield from self._read_status_quietly()
            if exc.code == mb.ERR_FAULT:
                try:
                    yield from self._recover_from_watchdog()
                except (BoardTimeout, BoardError, mb.ProtocolError):
                    pass  # still latched: the next cycle tries again
        except mb.ProtocolError as exc:
            # a well-sealed reply with bad contents (firmware bug, or a corruption the 8-bit
            # checksum missed): rejected and counted, the board stays in service; the next
            # cycle re-sends. Repeated ones show as last_error / diagnostics WARN.
            self.malformed_replies += 1
            with self.lock:
                self.fb.last_error = str(exc)
            self._sent = None
        except RuntimeError as exc:       # wrong board on this port
            self.board_errors += 1
            self._mark_lost(str(exc))

    def _recover_from_watchdog(self) -> Steps[None]:
        """Clear a latched communication fault when it is the only fault and this cycle has
        reached the board: the board's command watchdog fired while the host was silent
        (it then holds, velocity 0), and the host is talking again, with a command that
        is itself fresh or a stop (see the driver's command timeout). Any other fault
        stays latched for the operator. Raises what the board's client raises."""
        with self.lock:
            if self.fb.faults != mb.FAULT_COMMUNICATION or not self.fb.connected:
                return
        left = yield from self.client.command_steps("+CLR")
        try:
            faults = int(left.fields[0], 16) if left.fields else mb.FAULT_NONE
        except ValueError as exc:
            raise mb.ProtocolError("+CLR: need a hexadecimal fault word") from exc
        with self.lock:
            self.fb.faults = faults
        self.watchdog_recoveries += 1
        self._sent = None

    def _read_status_quietly(self) -> Steps[None]:
        try:
            st = mb.FullStatus.from_reply((yield from self.client.command_steps("+STA?")))
            with self.lock:
                self.fb.enabled, self.fb.mode, self.fb.faults = st.enabled, st.mode, st.faults
        except (BoardTimeout, BoardError, mb.ProtocolError):
            pass

    def _send(self, cmd: JointCommand) -> Steps[None]:
        mode = cmd.mode
        if mode not in (mb.MODE_DISABLED, mb.MODE_VELOCITY, mb.MODE_POSITION, mb.MODE_HOLD) or \
                not math.isfinite(cmd.setpoint) or not math.isfinite(cmd.velocity_limit):
            mode = mb.MODE_HOLD
        want_enabled = mode != mb.MODE_DISABLED
        if self.fb.enabled != want_enabled or not self.fb.connected:
            st = mb.ShortStatus.from_reply((yield from self.client.command_steps("+EN", int(want_enabled))))
            self._apply_short(st)
            with self.lock:
                self.fb.enabled = want_enabled
                if not want_enabled:
                    self.fb.mode = mb.MODE_DISABLED
        if mode == mb.MODE_DISABLED:
            r = yield from self.client.command_steps("+ENC?")
            try:
                pos, vel = (int(f) for f in r.fields)
            except ValueError as exc:       # also a wrong field count
                raise mb.ProtocolError("+ENC: need 2 numbers") from exc
            self._apply_short(mb.ShortStatus(pos, vel, self.fb.faults))
            return
        if mode == mb.MODE_VELOCITY:
            r = yield from self.client.command_steps("+VEL", self.to_counts(cmd.setpoint))
        elif mode == mb.MODE_POSITION:
            vmax = self.to_counts(abs(cmd.velocity_limit)) if cmd.velocity_limit > 0 else 0
            r = yield from self.client.command_steps("+POS", self.to_counts(cmd.setpoint), *([vmax] if vmax else []))
        else:
            r = yield from self.client.command_steps("+HOLD")
        self._apply_short(mb.ShortStatus.from_reply(r))
        with self.lock:
            self.fb.mode = mode

    def snapshot(self) -> JointFeedback:
        with self.lock:
            return JointFeedback(**self.fb.__dict__)

    def close(self) -> None:
        """Best effort: disable the power stage, then close the port."""
        if self.link.connected:
            try:
                self.client.retries = 0
                self.client.command("+EN", 0)
            except (BoardTimeout, BoardError, mb.ProtocolError):
                pass
        self.link.close()
