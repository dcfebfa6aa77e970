"""Fake devices for the driver tests: real pseudo-terminals behind a symlink, FIFOs.

ROS-free (stdlib + b2p2_core only), so the core tests use it too: tests/core/test_drivers_*.py
put tests/ros on sys.path. ``MotorBoardSim`` is THE motor-board emulator of the driver
tests and benchmarks; ``SensorBoardStreamer`` the sensor board; ``FifoJoystick`` the
kernel side of /dev/input/jsN; ``sensor_garbage`` the line-damage generator.

``PtyDevice`` opens a pty pair, makes the slave raw, and exposes it at ``link`` (a
symlink, the path the driver's ``port`` names). ``unplug()`` closes the master (the
driver's reads fail with EIO); ``replug()`` opens a new pty and re-points the symlink.
"""

from __future__ import annotations

import errno
import os
import random
import select
import threading
import time
import tty
from pathlib import Path
from typing import Callable

from b2p2_core.joystick.events import JS_EVENT_AXIS, JS_EVENT_BUTTON, JS_EVENT_INIT, JsEvent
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
            time.sleep(timeout)   # EIO while no one holds the slave open: do not spin
        return b""

    def close(self) -> None:
        self.unplug()


def sensor_garbage(rng: random.Random, kind: int, enc: sb.SensorFrameEncoder, frame: sb.SensorFrame,
                   max_junk: int = 120) -> bytes:
    """One chunk of line damage, ``kind`` 0..3: random bytes (1..max_junk), a valid frame with a
    corrupted byte (CRC-16 detects it), a truncated frame, a fake header (sync + bogus fields)."""
    if kind == 0:
        return bytes(rng.randrange(256) for _ in range(rng.randint(1, max_junk)))
    if kind == 1:
        f = bytearray(enc.encode(frame))
        f[rng.randrange(2, len(f))] ^= rng.randrange(1, 256)   # <= 8 flipped bits in one byte
        return bytes(f)
    if kind == 2:
        return enc.encode(frame)[: rng.randint(1, sb.FRAME_SIZE - 1)]
    return sb.SYNC + bytes([rng.choice([1, 2]), 1, rng.randrange(256), rng.randrange(256), rng.randrange(256)])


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
            now = time.monotonic()
            if now - t > self.period:      # stalled (GIL, loaded CPU): a real board does not burst to catch up
                t = now
            self.stop_event.wait(max(0.0, t - now))

    def stop(self) -> None:
        self.stop_event.set()
        self.join(2.0)


class MotorBoardSim(threading.Thread):
    """One emulated motor board on a PtyDevice with a first-order plant (counts).

    ``drop_first``: the next n replies are swallowed (the command is executed, the answer
    lost: the client's timeout/retry path); ``mute``: no reply at all; ``garble``: replies
    corrupted. ``path``: what a serial client opens (the PtyDevice's symlink).
    """

    def __init__(self, dev: PtyDevice, name: str, drop_first: int = 0) -> None:
        super().__init__(daemon=True)
        self.dev = dev
        self.board = mb.MotorBoardEmulator(name)
        self.stop_event = threading.Event()
        self.mute = threading.Event()       # set: the board stops answering
        self.garble = threading.Event()     # set: replies corrupted
        self.drop_first = drop_first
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
            if self.drop_first > 0:
                self.drop_first -= 1
                continue
            if self.garble.is_set():
                reply = reply.replace(b"*", b"#")
            self.dev.write(reply)

    @property
    def path(self) -> str:
        return str(self.dev.link)

    def stop(self) -> None:
        self.stop_event.set()
        self.join(2.0)


class FifoJoystick:
    """The kernel side of /dev/input/jsN, played through a FIFO."""

    def __init__(self, path: Path, n_axes: int = 8, n_buttons: int = 11) -> None:
        self.path = path
        if not path.exists():
            os.mkfifo(path)
        self.n_axes, self.n_buttons = n_axes, n_buttons
        self.fd = -1
        self.t0 = time.monotonic()

    def plug(self, timeout: float = 20.0) -> None:
        """Open the writer end (blocks until the driver opens it) and send the init burst."""
        box: dict = {}
        t = threading.Thread(target=lambda: box.setdefault("fd", os.open(self.path, os.O_WRONLY)), daemon=True)
        t.start()
        t.join(timeout)
        assert "fd" in box, "joy_driver never opened the stand-in"
        self.fd = box["fd"]
        burst = b""
        for a in range(self.n_axes):  # triggers (2, 5) rest at -32767: joy reads +1.0
            burst += JsEvent(self.ms(), -32767 if a in (2, 5) else 0, JS_EVENT_AXIS | JS_EVENT_INIT, a).pack()
        for b in range(self.n_buttons):
            burst += JsEvent(self.ms(), 0, JS_EVENT_BUTTON | JS_EVENT_INIT, b).pack()
        os.write(self.fd, burst)

    def ms(self) -> int:
        return int((time.monotonic() - self.t0) * 1000)

    def axis(self, n: int, value: int) -> None:
        os.write(self.fd, JsEvent(self.ms(), value, JS_EVENT_AXIS, n).pack())

    def button(self, n: int, pressed: bool) -> None:
        os.write(self.fd, JsEvent(self.ms(), int(pressed), JS_EVENT_BUTTON, n).pack())

    def unplug(self) -> float:
        t = time.monotonic()
        os.close(self.fd)
        self.fd = -1
        return t
