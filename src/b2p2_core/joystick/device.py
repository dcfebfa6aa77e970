"""Find and read a Linux joystick, with hot-plug (no ROS).

Discovery follows ROS joy: ``dev`` (an explicit path, joy_linux's parameter) wins; else
``device_name`` (matched against the kernel's name, JSIOCGNAME) among /dev/input/js*;
else ``device_id`` N -> /dev/input/jsN. A path that is not a character device (a FIFO
or file with the kernel's event structs: the tests' stand-in) is read the same way;
there the ioctls fail and the name is unknown.

A device is *connected* once bytes arrive; EOF (a stand-in's writer closed) or an I/O
error (ENODEV: unplugged) closes it and discovery starts again.
"""

from __future__ import annotations

import errno
import fcntl
import glob
import os
import select
import stat
import struct
from dataclasses import dataclass


def _ioc_read(nr: int, size: int) -> int:
    return (2 << 30) | (size << 16) | (ord("j") << 8) | nr


JSIOCGAXES = _ioc_read(0x11, 1)
JSIOCGBUTTONS = _ioc_read(0x12, 1)


def JSIOCGNAME(length: int) -> int:  # noqa: N802 - kernel macro name
    return _ioc_read(0x13, length)


def device_name(fd: int) -> str:
    """Kernel name of an open joystick, "" when the ioctl does not apply (stand-ins)."""
    try:
        buf = fcntl.ioctl(fd, JSIOCGNAME(128), bytes(128))
        return buf.split(b"\0", 1)[0].decode(errors="replace")
    except OSError:
        return ""


def device_counts(fd: int) -> tuple[int, int]:
    """(axes, buttons) of an open joystick, (0, 0) when unknown."""
    try:
        a = struct.unpack("B", fcntl.ioctl(fd, JSIOCGAXES, b"\0"))[0]
        b = struct.unpack("B", fcntl.ioctl(fd, JSIOCGBUTTONS, b"\0"))[0]
        return a, b
    except OSError:
        return 0, 0


def name_of_path(path: str) -> str:
    """Name of /dev/input/jsN from sysfs (no open needed), "" if unknown."""
    base = os.path.basename(path)
    try:
        with open(f"/sys/class/input/{base}/device/name", encoding="utf-8") as f:
            return f.read().strip()
    except OSError:
        return ""


def list_joysticks(pattern: str = "/dev/input/js*") -> list[tuple[str, str]]:
    """[(path, name)] of the joysticks present."""
    return [(p, name_of_path(p)) for p in sorted(glob.glob(pattern))]


def resolve(dev: str, device_id: int, device_name_wanted: str, pattern: str = "/dev/input/js*") -> str | None:
    """The path to open, or None when no matching device is present."""
    if dev:
        return dev if os.path.exists(dev) else None
    if device_name_wanted:
        for path, name in list_joysticks(pattern):
            if name == device_name_wanted:
                return path
        return None
    path = f"/dev/input/js{device_id}"
    return path if os.path.exists(path) else None


def list_evdev_joysticks() -> list[tuple[str, str]]:
    """[(path, name)] of evdev gamepads: /dev/input/by-id/*-event-joystick, sorted."""
    out = []
    for link in sorted(glob.glob("/dev/input/by-id/*-event-joystick")):
        real = os.path.realpath(link)
        out.append((real, name_of_path(real)))
    return out


def resolve_evdev(dev: str, device_id: int, device_name_wanted: str) -> str | None:
    """evdev counterpart of :func:`resolve`: device_id = N-th gamepad of /dev/input/by-id."""
    if dev:
        return dev if os.path.exists(dev) else None
    pads = list_evdev_joysticks()
    if device_name_wanted:
        for path, name in pads or [(p, name_of_path(p)) for p in sorted(glob.glob("/dev/input/event*"))]:
            if name == device_name_wanted:
                return path
        return None
    return pads[device_id][0] if device_id < len(pads) else None


@dataclass
class ReadResult:
    data: bytes = b""
    lost: str = ""          # non-empty: the device went away (reason)


class JoystickDevice:
    """One open device (fd, non-blocking). ``read(timeout)`` -> ReadResult."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        st = os.fstat(self.fd)
        self.is_char_device = stat.S_ISCHR(st.st_mode)
        self.name = device_name(self.fd) if self.is_char_device else ""
        self.axes, self.buttons = device_counts(self.fd) if self.is_char_device else (0, 0)
        self.got_data = False

    def read(self, timeout: float) -> ReadResult:
        try:
            r, _, _ = select.select([self.fd], [], [], max(0.0, timeout))
        except (OSError, ValueError) as exc:
            return ReadResult(lost=f"select failed: {exc}")
        if not r:
            return ReadResult()
        try:
            data = os.read(self.fd, 4096)
        except BlockingIOError:
            return ReadResult()
        except OSError as exc:
            return ReadResult(lost=f"read failed: {os.strerror(exc.errno) if exc.errno else exc}")
        if not data:
            return ReadResult(lost="end of stream (device closed)")
        self.got_data = True
        return ReadResult(data=data)

    def close(self) -> None:
        try:
            os.close(self.fd)
        except OSError as exc:
            if exc.errno != errno.EBADF:
                raise
