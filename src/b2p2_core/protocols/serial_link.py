"""A serial port that survives its device vanishing and coming back (pyserial, no ROS).

``SerialLink(port)`` opens ``port`` (a device path or a symlink to one, e.g. a udev
name or the simulator's pty link) on demand. Any I/O error closes it; the next call to
``ensure_open()`` after ``reconnect_period`` tries again. If ``port`` is a symlink
whose target changes (a replugged device that got a new node), the link is re-opened
(the target is looked at once per ``reconnect_period`` at most: resolving the path costs a
system call per path component, and a driver asks at every cycle).
Thread safety: one reader thread and writers serialised by the caller.
"""

from __future__ import annotations

import os
import select
import threading
import time
from collections.abc import Callable

import serial


class SerialLink:
    def __init__(self, port: str, baud_rate: int, read_timeout: float = 0.02, reconnect_period: float = 0.5,
                 clock: Callable[[], float] = time.monotonic, exclusive: bool = False) -> None:
        self.port = port
        self.baud_rate = baud_rate
        self.read_timeout = read_timeout
        self.reconnect_period = reconnect_period
        self.clock = clock
        self.exclusive = exclusive
        self._ser: serial.Serial | None = None
        self._target = ""
        self._next_try = 0.0
        self._next_target_check = 0.0
        self._lock = threading.Lock()
        self.opens = 0            # successful opens
        self.losses = 0           # times an open device was lost
        self.last_error = ""

    @property
    def connected(self) -> bool:
        return self._ser is not None

    @property
    def reconnects(self) -> int:
        """Opens after the first one."""
        return max(0, self.opens - 1)

    def ensure_open(self) -> bool:
        """Open the port if closed and the retry period elapsed; True when open."""
        if self._ser is not None:
            return True
        now = self.clock()
        if now < self._next_try:
            return False
        self._next_try = now + self.reconnect_period
        try:
            target = os.path.realpath(self.port)
            ser = serial.Serial(self.port, self.baud_rate, timeout=self.read_timeout,
                                write_timeout=max(0.1, self.read_timeout), exclusive=self.exclusive or None)
        except (serial.SerialException, OSError, ValueError) as exc:
            self.last_error = str(exc)
            return False
        with self._lock:
            self._ser = ser
            self._target = target
        self.opens += 1
        self.last_error = ""
        return True

    def target_changed(self) -> bool:
        """The symlink now points elsewhere (or vanished): the open device is stale.
        Looked at once per ``reconnect_period`` at most (False in between)."""
        now = self.clock()
        if now < self._next_target_check:
            return False
        self._next_target_check = now + self.reconnect_period
        try:
            return os.path.realpath(self.port) != self._target or not os.path.exists(self.port)
        except OSError:
            return True

    def close(self, error: str = "") -> None:
        with self._lock:
            ser, self._ser = self._ser, None
        if ser is not None:
            if error:
                self.losses += 1
                self.last_error = error
            try:
                ser.close()
            except Exception:  # noqa: BLE001 - closing a dead port
                pass
            self._next_try = self.clock()  # retry at once; the period applies to failed opens

    def fileno(self) -> int | None:
        """The open port's descriptor (to wait on it with others), None when closed."""
        ser = self._ser
        if ser is None:
            return None
        try:
            return ser.fileno()
        except (serial.SerialException, OSError, AttributeError, ValueError):
            return None

    def read(self, size: int = 4096) -> bytes:
        """Up to ``size`` bytes, waiting ``read_timeout`` s at most for the first ones (b"" on
        timeout or when closed). Errors close the port.

        One ``select`` and one ``read`` on the port's descriptor (pyserial opened and
        configured it): pyserial's own read polls the input count and loops on a timeout
        object, three times the work for the short replies of a board at 100 Hz."""
        return self._read(size, self.read_timeout)

    def read_ready(self, size: int = 4096) -> bytes:
        """:meth:`read` without waiting, for a port a ``select`` found readable."""
        return self._read(size, None)

    def _read(self, size: int, timeout: float | None) -> bytes:
        ser = self._ser
        if ser is None:
            return b""
        try:
            fd = ser.fileno()
            if timeout is not None and not select.select([fd], [], [], timeout)[0]:
                return b""
            data = os.read(fd, size)
        except BlockingIOError:
            return b""
        except (serial.SerialException, OSError, TypeError, AttributeError, ValueError) as exc:
            self.close(f"read failed: {exc}")
            return b""
        if not data:  # readable yet empty: the device is gone (a pty whose other side closed)
            self.close("read failed: device reports readiness to read but returned no data")
        return data

    def write(self, data: bytes) -> bool:
        """Write all of ``data`` (waiting for room at most max(0.1 s, read_timeout)); False when
        closed or failed (errors close the port). On the descriptor, as :meth:`read`:
        pyserial's write waits on a second ``select`` after every write."""
        ser = self._ser
        if ser is None:
            return False
        try:
            fd = ser.fileno()
            rest = memoryview(data)
            deadline = None
            while rest:
                try:
                    rest = rest[os.write(fd, rest):]
                except BlockingIOError:
                    pass
                if rest:
                    if deadline is None:
                        deadline = time.monotonic() + max(0.1, self.read_timeout)
                    left = deadline - time.monotonic()
                    if left <= 0 or not select.select([], [fd], [], left)[1]:
                        raise OSError(f"write timed out with {len(rest)} of {len(data)} bytes left")
            return True
        except (serial.SerialException, OSError, TypeError, AttributeError, ValueError) as exc:
            self.close(f"write failed: {exc}")
            return False

    # the Transport protocol of MotorBoardClient
    def reset_input_buffer(self) -> None:
        ser = self._ser
        if ser is not None:
            try:
                ser.reset_input_buffer()
            except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
                self.close(f"flush failed: {exc}")
