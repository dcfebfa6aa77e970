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

import bisect
import errno
import math
import os
import random
import select
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path

from b2p2_core.joystick.events import JS_EVENT_AXIS, JS_EVENT_BUTTON, JS_EVENT_INIT, JsEvent
from b2p2_core.protocols import motor_board as mb
from b2p2_core.protocols import sensor_board as sb
from b2p2_core.protocols.motor_board_emulator import MotorBoardEmulator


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


def uart_resample(data: bytes, tx_baud: int, rx_baud: int, phase: float = 0.37) -> bytes:
    """What a UART receiving 8N1 at ``rx_baud`` reads from ``data`` sent 8N1 at ``tx_baud``.

    Bit-level model: the line idles high; the receiver waits for a falling edge, samples
    the start bit, 8 data bits (LSB first) and the stop bit at the middle of its own bit
    times; a framing error (stop bit low) is delivered as NUL, as Linux does without
    PARMRK / IGNPAR. ``phase`` (0..1 bit) shifts the first byte against the receiver.
    """
    bits: list[int] = []
    for b in data:
        bits += [0] + [(b >> i) & 1 for i in range(8)] + [1]
    tb, rb = 1.0 / tx_baud, 1.0 / rx_baud
    lows = [i for i, v in enumerate(bits) if v == 0]
    highs = [i for i, v in enumerate(bits) if v == 1]

    def index(t: float) -> int:
        return int(math.floor(t / tb + phase))

    def level(t: float) -> int:
        i = index(t)
        return bits[i] if 0 <= i < len(bits) else 1

    def next_at(t: float, where: list[int]) -> float | None:
        """Earliest time >= t at which the line is at the level listed in ``where``."""
        i = index(t)
        k = bisect.bisect_left(where, i)
        if k == len(where):
            return None
        return t if where[k] == i else (where[k] - phase + 1e-6) * tb

    out = bytearray()
    t: float | None = (1e-6 - phase) * tb      # the first start bit's edge
    while True:
        t = next_at(t, lows)                   # falling edge (or already low)
        if t is None:
            break
        if level(t + rb / 2) != 0:             # shorter than half a bit: no start bit
            t = (index(t) + 1 - phase + 1e-6) * tb
            continue
        v = 0
        for i in range(8):
            v |= level(t + rb * (1.5 + i)) << i
        stop = level(t + rb * 9.5)
        out.append(v if stop else 0)
        t = t + rb * 9.5
        if not stop:                           # a framing error / break: wait for the line to rise
            t = next_at(t, highs)
            if t is None:
                break
    return bytes(out)


MOTOR_GARBAGE_KINDS = ("random", "high_bit", "wrong_baud", "truncated", "bad_checksum", "burst", "nul_crlf_storm",
                       "overlong", "board_err", "mutated")


def _mutate_once(rng: random.Random, line: bytes) -> bytes:
    """One byte substituted, inserted or deleted inside the body or checksum of ``line``
    (``body*HH\\r\\n``); the XOR checksum detects every such change (an inserted NUL or
    control byte is refused as non-printable)."""
    b = bytearray(line.rstrip(b"\r\n"))
    op = rng.randrange(3)
    if op == 0:
        i = rng.randrange(len(b))
        b[i] = rng.choice([c for c in range(256) if c not in (b[i], 0x2B)])   # not a new '+': no new reply start
    elif op == 1:    # inside (before the first or after the last byte it would be garbage next to a valid reply)
        i = rng.randrange(1, len(b))
        b[i:i] = bytes([rng.choice([0, 1, 9, 0x1B, 0x7F, 0x80 | rng.randrange(128)])])
    else:
        del b[rng.randrange(len(b))]
    return bytes(b) + b"\r\n"


def motor_garbage(rng: random.Random, kind: str, reply: bytes, stale: Callable[[], bytes]) -> bytes:
    """One chunk of reply-line damage for the motor-board link (host side), ``kind`` in
    MOTOR_GARBAGE_KINDS. ``reply``: the board's real reply (``body*HH\\r\\n``) whose damaged
    copies are made; ``stale()``: a well-formed reply to another command (bursts).
    None of the chunks contains a valid reply with ``reply``'s keyword. Chunks may end
    without a terminator (they are glued to the next reply)."""
    term = rng.choice([b"", b"\r\n", b"\r", b"\n"])
    if kind == "random":
        return bytes(rng.randrange(256) for _ in range(rng.randint(1, 120))) + term
    if kind == "high_bit":       # what a mismatched baud rate mostly looks like
        return bytes(rng.choice([0x00, 0x80, 0xF8, 0xFE, 0xE0, 0xFC, 0xC0, 0x1C]) | rng.choice([0, 0x80])
                     for _ in range(rng.randint(1, 300))) + term
    if kind == "wrong_baud":     # real replies as a receiver at 115200 sees them sent at another rate
        tx = rng.choice([1200, 9600, 19200, 38400, 57600, 230400, 460800])
        return uart_resample(stale() + reply, tx, mb.BAUD_RATE, rng.random())
    if kind == "truncated":      # cut before its '*': what follows cannot complete it by chance
        return reply[:rng.randint(1, reply.index(b"*"))]
    if kind == "bad_checksum":
        body = reply.rstrip(b"\r\n")[:-2]
        good = int(reply.rstrip(b"\r\n")[-2:], 16)
        return body + b"%02X" % (good ^ rng.randrange(1, 256)) + b"\r\n"
    if kind == "burst":
        return b"".join(stale() for _ in range(rng.randint(5, 40)))
    if kind == "nul_crlf_storm":
        return bytes(rng.choice(b"\x00\r\n") for _ in range(rng.randint(1, 600)))
    if kind == "overlong":
        n = rng.randint(mb.MAX_LINE + 1, 2000)
        return bytes(rng.choice(b"+*,:-0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ") for _ in range(n)) + term
    if kind == "board_err":      # the board complains about a line it could not read
        return mb.seal(f"+ERR:?,{rng.choice([mb.ERR_CHECKSUM, mb.ERR_UNKNOWN_COMMAND, mb.ERR_LINE_TOO_LONG])}",
                       b"\r\n")
    if kind == "mutated":
        return _mutate_once(rng, reply)
    raise ValueError(kind)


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
        self.board = MotorBoardEmulator(name)
        self.stop_event = threading.Event()
        self.mute = threading.Event()       # set: the board stops answering
        self.garble = threading.Event()     # set: replies corrupted
        self.drop_first = drop_first
        self.last = time.monotonic()
        self.lines = 0
        self.noisy = threading.Event()      # set: replies damaged by motor_garbage (see noise_*)
        self.noise_rng = random.Random(0)
        self.noise_lose = 0.08              # share of replies replaced by garbage alone (lost)
        self.noise_malformed = 0.03         # share replaced by a well-sealed but malformed reply
        self.damaged = 0                    # replies sent damaged (with garbage before them)
        self.lost = 0                       # replies replaced by garbage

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
            elif self.noisy.is_set():
                reply = self._noise(reply)
            self._write_all(reply)

    def _stale(self, keyword: str) -> bytes:
        """A well-formed reply to another command than ``keyword``'s (a late one)."""
        s = self.board.state
        return self.rng_choice([r for r in (mb.seal(f"+ENC:{s.position - 17},{s.velocity}", b"\r\n"),
                                             mb.seal(f"+FLT:{s.faults:X}", b"\r\n"),
                                             mb.seal(f"+WDT:{s.watchdog_ms}", b"\r\n"))
                                if mb.parse_reply(r).keyword != keyword])

    def rng_choice(self, seq):
        return seq[self.noise_rng.randrange(len(seq))]

    def _noise(self, reply: bytes) -> bytes:
        """Garbage before every reply (1..3 chunks of motor_garbage); some replies lost or malformed."""
        rng = self.noise_rng
        kw = mb.parse_reply(reply).keyword
        junk = b"".join(motor_garbage(rng, self.rng_choice(MOTOR_GARBAGE_KINDS), reply, lambda: self._stale(kw))
                        for _ in range(rng.randint(1, 3)))
        u = rng.random()
        if u < self.noise_lose:
            self.lost += 1
            return junk
        if u < self.noise_lose + self.noise_malformed:   # firmware bug: sealed, but not numbers
            self.lost += 1
            return junk + mb.seal(f"+{kw}:x{rng.randrange(99)},,zz" if kw != "OK" else "+OK:?", b"\r\n")
        self.damaged += 1
        return junk + b"\r\n" * rng.randint(0, 1) + reply

    def _write_all(self, data: bytes, timeout: float = 0.5) -> None:
        off = 0
        deadline = time.monotonic() + timeout
        while off < len(data) and time.monotonic() < deadline and not self.stop_event.is_set():
            n = self.dev.write(data[off:])
            if n == 0:
                if self.dev.master < 0:
                    return
                self.stop_event.wait(0.001)   # the pty is full: let the reader drain it
            off += n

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
