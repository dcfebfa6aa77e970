"""evdev (``struct input_event``) -> joystick-API events, ordered like the kernel's joydev.

So that one teleop mapping serves both backends, axes are numbered in ABS code order
and buttons like joydev does (codes >= BTN_JOYSTICK first, then BTN_MISC..BTN_JOYSTICK-1,
each in code order), and axis values are rescaled from the device's [min, max] to the
joystick API's -32767..32767. The current state (absinfo values, pressed keys) becomes
the init burst, so triggers report their true rest value from the start; a stand-in
without ioctls takes each axis's rest at the centre, or at ``min`` for one-sided axes
(triggers, min = 0).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from b2p2_core.joystick.events import (
    EV_ABS,
    EV_KEY,
    JS_AXIS_MAX,
    JS_EVENT_AXIS,
    JS_EVENT_BUTTON,
    JS_EVENT_INIT,
    InputEvent,
    JsEvent,
)

ABS_X, ABS_Y, ABS_Z, ABS_RX, ABS_RY, ABS_RZ, ABS_HAT0X, ABS_HAT0Y = 0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x10, 0x11
BTN_MISC, BTN_JOYSTICK = 0x100, 0x120
BTN_A, BTN_B, BTN_X, BTN_Y, BTN_TL, BTN_TR = 0x130, 0x131, 0x133, 0x134, 0x136, 0x137
BTN_SELECT, BTN_START, BTN_MODE, BTN_THUMBL, BTN_THUMBR = 0x13A, 0x13B, 0x13C, 0x13D, 0x13E
KEY_MAX = 0x2FF


@dataclass(frozen=True)
class AxisInfo:
    code: int
    minimum: int
    maximum: int
    value: int | None = None     # current value (absinfo); None = unknown (stand-in)

    @property
    def rest(self) -> int:
        if self.value is not None:
            return self.value
        return self.minimum if self.minimum == 0 else (self.minimum + self.maximum) // 2


# chosen defaults for a stand-in without ioctls: an Xbox 360 pad on the xpad driver
XPAD_AXES = (AxisInfo(ABS_X, -32768, 32767), AxisInfo(ABS_Y, -32768, 32767), AxisInfo(ABS_Z, 0, 255),
             AxisInfo(ABS_RX, -32768, 32767), AxisInfo(ABS_RY, -32768, 32767), AxisInfo(ABS_RZ, 0, 255),
             AxisInfo(ABS_HAT0X, -1, 1), AxisInfo(ABS_HAT0Y, -1, 1))
XPAD_BUTTONS = (BTN_A, BTN_B, BTN_X, BTN_Y, BTN_TL, BTN_TR, BTN_SELECT, BTN_START, BTN_MODE, BTN_THUMBL, BTN_THUMBR)


def joydev_button_order(codes: Iterable[int]) -> list[int]:
    codes = sorted(set(c for c in codes if BTN_MISC <= c <= KEY_MAX))
    return [c for c in codes if c >= BTN_JOYSTICK] + [c for c in codes if c < BTN_JOYSTICK]


class EvdevMapper:
    def __init__(self, axes: Sequence[AxisInfo], buttons: Iterable[int], pressed: Iterable[int] = ()) -> None:
        self.axes = sorted(axes, key=lambda a: a.code)
        self.axis_index = {a.code: i for i, a in enumerate(self.axes)}
        self.buttons = joydev_button_order(buttons)
        self.button_index = {c: i for i, c in enumerate(self.buttons)}
        self.pressed = set(pressed)
        self.ignored = 0

    def scale(self, info: AxisInfo, value: int) -> int:
        span = info.maximum - info.minimum
        if span <= 0:
            return 0
        v = (2.0 * (value - info.minimum) / span - 1.0) * JS_AXIS_MAX
        return int(round(max(-JS_AXIS_MAX, min(JS_AXIS_MAX, v))))

    def init_events(self) -> list[JsEvent]:
        out = [JsEvent(0, self.scale(a, a.rest), JS_EVENT_AXIS | JS_EVENT_INIT, i) for i, a in enumerate(self.axes)]
        out += [JsEvent(0, int(c in self.pressed), JS_EVENT_BUTTON | JS_EVENT_INIT, i) for i, c in enumerate(self.buttons)]
        return out

    def translate(self, ev: InputEvent) -> JsEvent | None:
        t = (ev.sec * 1000 + ev.usec // 1000) & 0xFFFFFFFF
        if ev.type == EV_ABS and ev.code in self.axis_index:
            i = self.axis_index[ev.code]
            return JsEvent(t, self.scale(self.axes[i], ev.value), JS_EVENT_AXIS, i)
        if ev.type == EV_KEY and ev.code in self.button_index:
            if ev.value == 2:  # key autorepeat: not a change
                return None
            return JsEvent(t, 1 if ev.value else 0, JS_EVENT_BUTTON, self.button_index[ev.code])
        if ev.type not in (0,):  # EV_SYN is expected; anything else is counted
            self.ignored += 1
        return None


def mapper_from_device(path: str) -> EvdevMapper | None:
    """Capabilities and current state of a real evdev device (python-evdev); None if not one."""
    try:
        import evdev  # type: ignore[import-not-found]

        dev = evdev.InputDevice(path)
    except Exception:  # noqa: BLE001 - not an evdev device (stand-in), no permission, no module
        return None
    try:
        caps = dev.capabilities(absinfo=True)
        axes = [AxisInfo(code, info.min, info.max, info.value) for code, info in caps.get(EV_ABS, [])]
        buttons = list(caps.get(EV_KEY, []))
        pressed = dev.active_keys()
        return EvdevMapper(axes, buttons, pressed)
    finally:
        dev.close()
