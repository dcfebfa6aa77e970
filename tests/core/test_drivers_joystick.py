"""Joystick events, joy semantics, device stand-ins (FIFO with kernel js_event structs)."""

from __future__ import annotations

import os
import threading

import pytest

from b2p2_core.joystick.device import JoystickDevice, resolve
from b2p2_core.joystick.events import (
    INPUT_EVENT,
    JS_EVENT_AXIS,
    JS_EVENT_BUTTON,
    JS_EVENT_INIT,
    EventParser,
    InputEvent,
    JsEvent,
)
from b2p2_core.joystick.state import JoyState, scale_axis


def test_struct_sizes_match_the_kernel():
    assert len(JsEvent(0, 0, 1, 0).pack()) == 8
    assert INPUT_EVENT.size == 24
    assert EventParser(evdev=True).feed(InputEvent(1, 2, 3, 4, -5).pack()) == [InputEvent(1, 2, 3, 4, -5)]


def test_scale_axis_deadzone_rescale_and_sign():
    assert scale_axis(0, 0.05) == 0.0
    assert scale_axis(1600, 0.05) == 0.0          # inside 0.05 * 32767 = 1638
    assert scale_axis(32767, 0.05) == -1.0        # joy inverts: stick down/right -> -1
    assert scale_axis(-32767, 0.05) == 1.0        # a released trigger -> +1.0
    assert scale_axis(-32768, 0.0) == 1.0
    half = scale_axis(-(1638.35 + 0.5 * (32767 - 1638.35)), 0.05)
    assert half == pytest.approx(0.5, abs=1e-4)   # rescaled outside the dead zone
    with pytest.raises(ValueError):
        JoyState(deadzone=1.0)


def test_parser_handles_split_reads_and_unknown_types():
    data = b"".join(JsEvent(k, k * 100, JS_EVENT_AXIS, k).pack() for k in range(5)) + JsEvent(9, 1, 0x04, 0).pack()
    p = EventParser()
    out = p.feed(data[:13]) + p.feed(data[13:])
    assert [e.value for e in out] == [0, 100, 200, 300, 400] and p.unknown == 1


def test_init_burst_gives_true_rest_values_and_readiness():
    s = JoyState(deadzone=0.05, autorepeat_rate=0.0)
    for ev in [JsEvent(0, 0, JS_EVENT_AXIS | JS_EVENT_INIT, 0), JsEvent(0, -32767, JS_EVENT_AXIS | JS_EVENT_INIT, 2),
               JsEvent(0, 0, JS_EVENT_BUTTON | JS_EVENT_INIT, 4)]:
        s.apply(ev)
    assert not s.ready and not s.due(1.0)  # nothing published before the state is complete
    s.mark_ready()
    assert s.due(1.0) and s.axes == [0.0, 0.0, 1.0] and s.buttons == [0, 0, 0, 0, 0]
    s.published(1.0)
    assert not s.due(1.5)


def test_coalesce_autorepeat_and_sticky():
    s = JoyState(coalesce_interval=0.01, autorepeat_rate=20.0, sticky_buttons=True)
    s.mark_ready()
    s.published(0.0)
    s.apply(JsEvent(1, 5000, JS_EVENT_AXIS, 0))
    assert not s.due(0.005) and s.due(0.011)          # axes coalesced
    s.published(0.011)
    assert not s.due(0.05) and s.due(0.062)           # autorepeat at 20 Hz
    s.published(0.062)
    s.apply(JsEvent(2, 1, JS_EVENT_BUTTON, 3))
    assert s.due(0.063) and s.buttons[3] == 1        # buttons publish at once
    s.published(0.063)
    s.apply(JsEvent(3, 0, JS_EVENT_BUTTON, 3))
    assert s.buttons[3] == 1                          # sticky: release ignored
    s.apply(JsEvent(4, 1, JS_EVENT_BUTTON, 3))
    assert s.buttons[3] == 0                          # second press toggles off


def test_fifo_stand_in_read_and_loss(tmp_path):
    fifo = tmp_path / "js0"
    os.mkfifo(fifo)
    assert resolve(str(fifo), 0, "") == str(fifo)
    assert resolve(str(tmp_path / "nope"), 0, "") is None
    assert resolve("", 250, "") is None
    got = {}

    def writer():
        fd = os.open(fifo, os.O_WRONLY)  # blocks until the reader opens
        os.write(fd, JsEvent(0, -32767, JS_EVENT_AXIS | JS_EVENT_INIT, 5).pack())
        got["w"] = fd

    t = threading.Thread(target=writer)
    t.start()
    dev = JoystickDevice(str(fifo))
    t.join(5)
    assert not dev.is_char_device and dev.name == ""
    r = dev.read(2.0)
    assert len(r.data) == 8 and not r.lost
    os.close(got["w"])
    r = dev.read(2.0)
    assert r.lost and "end of stream" in r.lost
    dev.close()


def test_evdev_mapping_matches_joydev_order_and_trigger_rest():
    from b2p2_core.joystick.evdev_map import (
        ABS_RZ,
        ABS_Y,
        BTN_A,
        BTN_TL,
        XPAD_AXES,
        XPAD_BUTTONS,
        EvdevMapper,
        joydev_button_order,
    )
    from b2p2_core.joystick.events import EV_ABS, EV_KEY

    m = EvdevMapper(XPAD_AXES, XPAD_BUTTONS)
    s = JoyState(autorepeat_rate=0.0)
    for ev in m.init_events():
        s.apply(ev)
    s.mark_ready()
    assert len(s.axes) == 8 and len(s.buttons) == 11
    assert s.axes[2] == 1.0 and s.axes[5] == 1.0 and s.axes[0] == 0.0   # triggers at rest read +1.0
    s.apply(m.translate(InputEvent(0, 0, EV_ABS, ABS_Y, -32768)))
    s.apply(m.translate(InputEvent(0, 0, EV_ABS, ABS_RZ, 255)))
    s.apply(m.translate(InputEvent(0, 0, EV_KEY, BTN_TL, 1)))
    assert s.axes[1] == 1.0 and s.axes[5] == -1.0 and s.buttons[4] == 1   # same indices as the js API
    assert m.translate(InputEvent(0, 0, EV_KEY, BTN_A, 2)) is None          # key repeat is no change
    assert joydev_button_order([0x130, 0x120, 0x100, 0x2C0]) == [0x120, 0x130, 0x2C0, 0x100]


def test_garbage_event_bytes_are_bounded_and_harmless():
    import random

    rng = random.Random(4)
    s = JoyState(autorepeat_rate=0.0)
    p = EventParser()
    for _ in range(2000):
        for ev in p.feed(bytes(rng.randrange(256) for _ in range(rng.randint(1, 50)))):
            s.apply(ev)
        if s.due(0.0):
            s.published(0.0)
    assert len(s.axes) <= 64 and len(s.buttons) <= 128 and s.rejected > 0 and p.unknown > 0
    assert all(-1.0 <= a <= 1.0 for a in s.axes) and set(s.buttons) <= {0, 1}
    s.limit(8, 11)
    s.apply(JsEvent(0, 1, JS_EVENT_BUTTON, 11))
    assert s.rejected > 0
