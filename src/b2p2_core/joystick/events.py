"""Kernel joystick event structs, parsed from raw bytes.

Joystick API (linux/joystick.h), 8 bytes::

    struct js_event { __u32 time; /* ms */ __s16 value; __u8 type; __u8 number; };

``type``: JS_EVENT_BUTTON 0x01, JS_EVENT_AXIS 0x02, OR-ed with JS_EVENT_INIT 0x80 for the
burst of synthetic events the kernel sends on open (the current state of every axis and
button: this is how triggers report their true rest value from the start). Axis values
-32767..32767.

evdev (linux/input.h), 24 bytes on 64-bit Linux::

    struct input_event { struct timeval time; __u16 type; __u16 code; __s32 value; };
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

JS_EVENT_BUTTON = 0x01
JS_EVENT_AXIS = 0x02
JS_EVENT_INIT = 0x80
JS_EVENT = struct.Struct("<IhBB")
JS_AXIS_MAX = 32767

INPUT_EVENT = struct.Struct("<qqHHi")  # 64-bit timeval
EV_SYN, EV_KEY, EV_ABS = 0x00, 0x01, 0x03


@dataclass(frozen=True)
class JsEvent:
    time_ms: int
    value: int
    type: int
    number: int

    @property
    def is_init(self) -> bool:
        return bool(self.type & JS_EVENT_INIT)

    @property
    def kind(self) -> int:
        return self.type & ~JS_EVENT_INIT

    def pack(self) -> bytes:
        return JS_EVENT.pack(self.time_ms & 0xFFFFFFFF, self.value, self.type, self.number)


@dataclass(frozen=True)
class InputEvent:
    sec: int
    usec: int
    type: int
    code: int
    value: int

    def pack(self) -> bytes:
        return INPUT_EVENT.pack(self.sec, self.usec, self.type, self.code, self.value)


class EventParser:
    """Split a byte stream into fixed-size events (a read may end mid-struct)."""

    def __init__(self, evdev: bool = False) -> None:
        self.evdev = evdev
        self.size = INPUT_EVENT.size if evdev else JS_EVENT.size
        self._buf = bytearray()
        self.unknown = 0    # events of an unknown type (ignored)

    def reset(self) -> None:
        self._buf.clear()

    def feed(self, data: bytes) -> list[JsEvent] | list[InputEvent]:
        self._buf += data
        n = len(self._buf) // self.size
        out: list = []
        for k in range(n):
            chunk = bytes(self._buf[k * self.size:(k + 1) * self.size])
            if self.evdev:
                out.append(InputEvent(*INPUT_EVENT.unpack(chunk)))
            else:
                ev = JsEvent(*JS_EVENT.unpack(chunk))
                if ev.kind not in (JS_EVENT_AXIS, JS_EVENT_BUTTON):
                    self.unknown += 1
                    continue
                out.append(ev)
        del self._buf[:n * self.size]
        return out
