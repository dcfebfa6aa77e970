"""Fake devices for the driver tests: real pseudo-terminals behind a symlink, FIFOs.

``PtyDevice`` opens a pty pair, makes the slave raw, and exposes it at ``link`` (a
symlink, the path the driver's ``port`` names). ``unplug()`` closes the master (the
driver's reads fail with EIO); ``replug()`` opens a new pty and re-points the symlink.
"""

from __future__ import annotations

import errno
import os
import select
import threading
import time
import tty
from pathlib import Path
from typing import Callable

from b2p2_core.protocols import motor_board as mb
from b2p2_core.protocols import sensor_board as sb


class PtyDevice:
    def __init__(self, link: Path) -> None:
        self.link = Path(link)
        self.master = -1
        self.lock = threading.Lock()
        self.generation = 0
        self.replug()

    def replug(self) -> None:
        with self.lock:
            if self.master >= 0:
                os.close(self.master)
            master, slave = os.openpty()
            tty.setraw(slave)
            name = os.ttyname(slave)
            os.close(slave)
            os.set_blocking(master, False)
            tmp = self.link.with_suffix(".tmp")
            if tmp.is_symlink() or tmp.exists():
                tmp.unlink()
            tmp.symlink_to(name)
            os.replace(tmp, self.link)
            self.master = master
            self.slave_name = name
            self.generation += 1

    def unplug(self, remove_link: bool = True) -> None:
        with self.lock:
            if self.master >= 0:
                os.close(self.master)
                self.master = -1
            if remove_link and self.link.is_symlink():
                self.link.unlink()

    def write(self, data: bytes) -> int:
        """Write what the line takes (non-blocking); returns bytes written (0 when unplugged/full)."""
        with self.lock:
            if self.master < 0:
                return 0
            try:
                return os.write(self.master, data)
            except (BlockingIOError, OSError):
                return 0

    def read(self, timeout: float = 0.01) -> bytes:
        with self.lock:
            fd = self.master
        if fd < 0:
            time.sleep(timeout)
            return b""
        try:
            r, _, _ = select.select([fd], [], [], timeout)
            if r:
                return os.read(fd, 4096)
        except BlockingIOError:
            return b""
        except (OSError, ValueError) as exc:
            if getattr(exc, "errno", None) not in (errno.EIO, errno.EBADF, None):
                raise
        return b""

    def close(self) -> None:
        self.unplug()


class SensorBoardStreamer(threading.Thread):
    """Streams frames (from ``make_frame()``) at ``rate`` Hz to a PtyDevice, like the board."""

    def __init__(self, dev: PtyDevice, make_frame: Callable[[], sb.SensorFrame], rate: float = 100.0) -> None:
        super().__init__(daemon=True)
        self.dev = dev
        self.make_frame = make_frame
        self.period = 1.0 / rate
        self.enc = sb.SensorFrameEncoder()
        self.stop_event = threading.Event()
        self.paused = threading.Event()
        self.sent = 0
        self.extra: list[bytes] = []       # raw bytes to inject before the next frame
        self.lock = threading.Lock()

    def inject(self, data: bytes) -> None:
        with self.lock:
            self.extra.append(data)

    def run(self) -> None:
        t = time.monotonic()
        while not self.stop_event.is_set():
            if not self.paused.is_set():
                with self.lock:
                    extra, self.extra = b"".join(self.extra), []
                frame = self.enc.encode(self.make_frame(), now_ms=int(time.monotonic() * 1000))
                data = extra + frame
                off = 0
                deadline = time.monotonic() + 0.5
                while off < len(data) and time.monotonic() < deadline and not self.stop_event.is_set():
                    n = self.dev.write(data[off:])
                    if n == 0:
                        if self.dev.master < 0:
                            break
                        time.sleep(0.001)
                    off += n
                if off == len(data):
                    self.sent += 1
            t += self.period
            self.stop_event.wait(max(0.0, t - time.monotonic()))

    def stop(self) -> None:
        self.stop_event.set()
        self.join(2.0)


class MotorBoardSim(threading.Thread):
    """One emulated motor board on a PtyDevice with a first-order plant (counts)."""

    def __init__(self, dev: PtyDevice, name: str) -> None:
        super().__init__(daemon=True)
        self.dev = dev
        self.board = mb.MotorBoardEmulator(name)
        self.stop_event = threading.Event()
        self.mute = threading.Event()       # set: the board stops answering
        self.garble = threading.Event()     # set: replies corrupted
        self.last = time.monotonic()
        self.lines = 0

    def _physics(self) -> None:
        now = time.monotonic()
        dt, self.last = now - self.last, now
        s = self.board.state
        self.board.check_watchdog(now)
        if s.mode == mb.MODE_VELOCITY:
            s.velocity = s.setpoint
        elif s.mode == mb.MODE_POSITION:
            err = s.setpoint - s.position
            vmax = s.velocity_limit or 10**9
            s.velocity = int(max(-vmax, min(vmax, err / 0.05)))
        else:
            s.velocity = 0
        s.position += int(round(s.velocity * dt))

    def run(self) -> None:
        while not self.stop_event.is_set():
            data = self.dev.read(0.005)
            self._physics()
            if not data:
                continue
            reply = self.board.feed(data)
            self.lines += 1
            if self.mute.is_set() or not reply:
                continue
            if self.garble.is_set():
                reply = reply.replace(b"*", b"#")
            self.dev.write(reply)

    def stop(self) -> None:
        self.stop_event.set()
        self.join(2.0)
