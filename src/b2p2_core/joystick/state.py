"""Joy-package semantics on top of joystick events (no ROS).

Follows ROS joy's Linux driver (joy_linux / joy): axis value a in -32767..32767,
deadzone d in [0, 1): values within +-32767 d read 0, the rest is rescaled to reach
+-1 at full travel, and the sign is inverted (stick up / left = +1; a released trigger
reads +1.0, fully pressed -1.0):

    a' = a - 32767 d (a > 32767 d), a + 32767 d (a < -32767 d), 0 otherwise
    axis = -a' / (32767 (1 - d))

Publishing: a button change publishes at once; axis changes are coalesced (at most one
message per ``coalesce_interval``); with ``autorepeat_rate`` > 0 the current state is
re-published at that rate even without events (so silence means a lost joystick).
``sticky_buttons``: a press toggles the published button, a release does nothing.
Nothing is published before the state is known: the kernel's init burst (js API) or the
device's absinfo (evdev) gives every axis its true rest value.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from b2p2_core.joystick.events import JS_AXIS_MAX, JS_EVENT_AXIS, JS_EVENT_BUTTON, JsEvent


def scale_axis(value: int, deadzone: float) -> float:
    """Kernel axis value -> joy axis in [-1, 1] (deadzone with rescaling, sign inverted)."""
    dz = JS_AXIS_MAX * deadzone
    v = float(max(-JS_AXIS_MAX, min(JS_AXIS_MAX, value)))
    if v > dz:
        v -= dz
    elif v < -dz:
        v += dz
    else:
        v = 0.0
    out = -v / (JS_AXIS_MAX * (1.0 - deadzone))
    return max(-1.0, min(1.0, out)) + 0.0  # + 0.0: no -0.0


@dataclass
class JoyState:
    deadzone: float = 0.05
    sticky_buttons: bool = False
    coalesce_interval: float = 0.001     # s
    autorepeat_rate: float = 20.0        # Hz, 0 = off
    min_axes: int = 0
    min_buttons: int = 0
    max_axes: int = 64                   # bound: events beyond it are rejected (garbage input)
    max_buttons: int = 128
    rejected: int = 0
    axes: list[float] = field(default_factory=list)
    buttons: list[int] = field(default_factory=list)
    _raw_buttons: list[int] = field(default_factory=list)
    ready: bool = False                  # state known (init burst done)
    _dirty: bool = False
    _publish_now: bool = False
    _last_publish: float = -1e9
    events: int = 0

    def __post_init__(self) -> None:
        if not 0.0 <= self.deadzone < 1.0:
            raise ValueError("deadzone must be in [0, 1)")
        self._grow(self.min_axes, self.min_buttons)

    def _grow(self, na: int, nb: int) -> None:
        while len(self.axes) < na:
            self.axes.append(0.0)
        while len(self.buttons) < nb:
            self.buttons.append(0)
            self._raw_buttons.append(0)

    def reset(self) -> None:
        """Device lost: forget the state (it is re-read from the next init burst)."""
        self.axes = []
        self.buttons = []
        self._raw_buttons = []
        self._grow(self.min_axes, self.min_buttons)
        self.ready = False
        self._dirty = self._publish_now = False
        self.max_axes, self.max_buttons = 64, 128

    def limit(self, axes: int, buttons: int) -> None:
        """Bound the arrays to what the device reports (ioctl); 0 = keep the default bound."""
        if axes > 0:
            self.max_axes = axes
        if buttons > 0:
            self.max_buttons = buttons

    def apply(self, ev: JsEvent) -> None:
        self.events += 1
        if (ev.kind == JS_EVENT_AXIS and ev.number >= self.max_axes) or \
                (ev.kind == JS_EVENT_BUTTON and ev.number >= self.max_buttons):
            self.rejected += 1
            return
        if ev.kind == JS_EVENT_AXIS:
            self._grow(ev.number + 1, 0)
            v = scale_axis(ev.value, self.deadzone)
            if v != self.axes[ev.number]:
                self.axes[ev.number] = v
                self._dirty = True
        elif ev.kind == JS_EVENT_BUTTON:
            self._grow(0, ev.number + 1)
            pressed = 1 if ev.value else 0
            prev = self._raw_buttons[ev.number]
            self._raw_buttons[ev.number] = pressed
            if self.sticky_buttons and not ev.is_init:
                if pressed and not prev:
                    self.buttons[ev.number] ^= 1
                    self._publish_now = True
            elif self.buttons[ev.number] != pressed:
                self.buttons[ev.number] = pressed
                self._publish_now = True
        if not ev.is_init and not self.ready:
            self.mark_ready()

    @property
    def button_pending(self) -> bool:
        """A button changed since the last publication (publish before the next event)."""
        return self._publish_now

    def mark_ready(self) -> None:
        """The init burst is over: publish the initial state at once."""
        self.ready = True
        self._publish_now = True

    def due(self, now: float) -> bool:
        """Should a Joy message be published now? (Call often; then ``published(now)``.)"""
        if not self.ready:
            return False
        if self._publish_now:
            return True
        if self._dirty and now - self._last_publish >= self.coalesce_interval:
            return True
        return self.autorepeat_rate > 0 and now - self._last_publish >= 1.0 / self.autorepeat_rate

    def next_deadline(self, now: float) -> float:
        """Seconds until ``due`` may become true without a new event (for a poll timeout)."""
        if not self.ready:
            return 0.05
        t = []
        if self._dirty:
            t.append(self._last_publish + self.coalesce_interval - now)
        if self.autorepeat_rate > 0:
            t.append(self._last_publish + 1.0 / self.autorepeat_rate - now)
        return max(0.0, min(t)) if t else 0.1

    def published(self, now: float) -> None:
        self._last_publish = now
        self._dirty = self._publish_now = False
