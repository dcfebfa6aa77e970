"""`ros2 run b2p2_control joy_driver`: a Linux joystick -> sensor_msgs/Joy on `joy`.

The joy package's parameters and behaviour (the Linux joystick API, /dev/input/jsN):
  device_id (N of /dev/input/jsN), device_name (kernel name; wins over device_id),
  dev (explicit path, joy_linux's parameter; wins over both), deadzone (with rescaling),
  autorepeat_rate (Hz, 0 = only on change), coalesce_interval_ms, sticky_buttons.
Axes follow joy: +1 stick up / left, a released trigger +1.0 and pressed -1.0; the
kernel's init burst gives every axis its true value before the first message, so a
trigger never reads 0 at rest. Hot-plug: the device is polled for every
`reconnect_period` s; a clear warning names what was looked for and what exists.
backend:=evdev reads /dev/input/event* (struct input_event) instead, numbered like joydev
so the same mappings apply; device_id is then the N-th /dev/input/by-id/*-event-joystick.
Also publishes joy/connected (std_msgs/Bool, reliable, transient_local) at once on
connect / loss, so teleop stops without waiting for its Joy timeout, and /diagnostics.
"""

from __future__ import annotations

import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Joy
from std_msgs.msg import Bool

from b2p2_control.drivers_common import diag_status
from b2p2_control.node_runtime import node_main
from b2p2_control.parameters import ParameterTable, declare_table, load_table
from b2p2_core.joystick.device import JoystickDevice, list_evdev_joysticks, list_joysticks, resolve, resolve_evdev
from b2p2_core.joystick.evdev_map import AxisInfo, EvdevMapper, mapper_from_device
from b2p2_core.joystick.events import EventParser, InputEvent
from b2p2_core.joystick.state import JoyState

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


PARAMETERS: ParameterTable = load_table("b2p2_control", "joy_driver")


class JoyDriver(Node):
    """A joystick device (joydev or evdev) read in a thread, published as sensor_msgs/Joy."""

    def __init__(self) -> None:
        super().__init__("joy_driver")
        v = declare_table(self, PARAMETERS)
        self.backend = v["backend"]
        if self.backend not in ("js", "evdev"):
            raise ValueError("backend must be 'js' or 'evdev'")
        self.device_id, self.device_name, self.dev = v["device_id"], v["device_name"], v["dev"]
        deadzone, rate, coalesce, sticky = (v["deadzone"], v["autorepeat_rate"], v["coalesce_interval_ms"],
                                            v["sticky_buttons"])
        self.reconnect_period, self.frame_id = v["reconnect_period"], v["frame_id"]
        ax, amin, amax, btn = v["evdev_axes"], v["evdev_axis_min"], v["evdev_axis_max"], v["evdev_buttons"]
        if not len(ax) == len(amin) == len(amax):
            raise ValueError("evdev_axes, evdev_axis_min and evdev_axis_max need the same length")
        self.standin_axes = [AxisInfo(int(c), int(lo), int(hi)) for c, lo, hi in zip(ax, amin, amax)]
        self.standin_buttons = [int(b) for b in btn]
        self.mapper: EvdevMapper | None = None
        self.state = JoyState(deadzone=deadzone, sticky_buttons=sticky, coalesce_interval=coalesce / 1000.0,
                              autorepeat_rate=rate)
        self.pub = self.create_publisher(Joy, "joy", 10)
        self.pub_conn = self.create_publisher(Bool, "joy/connected", LATCHED)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.parser = EventParser(evdev=self.backend == "evdev")
        self.device: JoystickDevice | None = None
        self.connected = False
        self.losses = 0
        self.connects = 0
        self.published = 0
        self.warned = False
        self._stop = threading.Event()
        self.pub_conn.publish(Bool(data=False))
        self.thread = threading.Thread(target=self._loop, name="joy_reader", daemon=True)
        self.thread.start()
        self.create_timer(1.0, self._diagnostics)

    def _what(self) -> str:
        if self.dev:
            return f"dev {self.dev!r}"
        if self.device_name:
            return f"device_name {self.device_name!r}"
        return f"device_id {self.device_id} (/dev/input/js{self.device_id})"

    def _set_connected(self, value: bool, why: str = "") -> None:
        if value == self.connected:
            return
        self.connected = value
        self.pub_conn.publish(Bool(data=value))
        if value:
            self.connects += 1
            name = self.device.name if self.device else ""
            self.get_logger().info(f"joystick connected: {self.device.path if self.device else '?'}"
                                   + (f" ({name})" if name else ""))
        else:
            self.losses += 1
            self.get_logger().warning(f"joystick lost: {why}; waiting for it to come back")

    def _close(self, why: str) -> None:
        if self.device is not None:
            self.device.close()
        self.device = None
        self.parser.reset()
        self.state.reset()
        self._set_connected(False, why)

    def _open(self) -> bool:
        evdev = self.backend == "evdev"
        path = (resolve_evdev if evdev else resolve)(self.dev, self.device_id, self.device_name)
        if path is None:
            if not self.warned:
                found = ", ".join(f"{p} ({n or 'unnamed'})"
                                  for p, n in (list_evdev_joysticks() if evdev else list_joysticks())) or "none"
                self.get_logger().warning(f"no joystick found for {self._what()}; joysticks present: {found}. "
                                          f"Polling every {self.reconnect_period:.1f} s (hot-plug).")
                self.warned = True
            return False
        try:
            self.device = JoystickDevice(path)
        except OSError as exc:
            if not self.warned:
                self.get_logger().warning(f"cannot open joystick {path}: {exc}; retrying")
                self.warned = True
            return False
        self.warned = False
        self.state.reset()
        self.state._grow(self.device.axes, self.device.buttons)
        self.state.limit(self.device.axes, self.device.buttons)
        if evdev:
            real = mapper_from_device(path) if self.device.is_char_device else None
            self.mapper = real or EvdevMapper(self.standin_axes, self.standin_buttons)
            for ev in self.mapper.init_events():  # the device's current state = the init burst
                self.state.apply(ev)
            if real is not None:
                self.state.mark_ready()
        return True

    def _loop(self) -> None:
        settle = 0.02  # s of quiet after the init burst = state complete
        while not self._stop.is_set():
            if self.device is None and not self._open():
                self._stop.wait(self.reconnect_period)
                continue
            dev = self.device
            assert dev is not None
            now = time.monotonic()
            timeout = settle if (self.state.events and not self.state.ready) else min(0.05, self.state.next_deadline(now))
            res = dev.read(timeout)
            if res.lost:
                got = dev.got_data
                self._close(res.lost)
                if not got:  # a stand-in with no writer yet: quiet retry
                    self._stop.wait(min(0.1, self.reconnect_period))
                continue
            if res.data:
                events = self.parser.feed(res.data)
                if self.mapper is not None and self.backend == "evdev":
                    if not self.state.ready:
                        self.state.mark_ready()  # stand-in: first bytes = device present
                    events = [j for j in (self.mapper.translate(e) for e in events if isinstance(e, InputEvent))
                              if j is not None]
                for ev in events:
                    self.state.apply(ev)
                    if self.state.ready and self.state.button_pending:
                        # like joy_linux: every button change gets its own message, so a
                        # press and release read together are both seen
                        self._set_connected(True)
                        self._publish(time.monotonic())
            elif self.state.events and not self.state.ready and dev.got_data:
                self.state.mark_ready()  # the init burst is over
            now = time.monotonic()
            if self.state.ready and not self.connected:
                self._set_connected(True)
            if self.state.due(now):
                self._publish(now)

    def _publish(self, now: float) -> None:
        msg = Joy()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.frame_id
        msg.axes = [float(a) for a in self.state.axes]
        msg.buttons = [int(b) for b in self.state.buttons]
        self.pub.publish(msg)
        self.published += 1
        self.state.published(now)

    def _diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        path = self.device.path if self.device else ""
        level = DiagnosticStatus.OK if self.connected else DiagnosticStatus.WARN
        msg = f"connected: {path}" if self.connected else f"no joystick ({self._what()})"
        arr.status = [diag_status(f"{self.get_name()}: joystick", path or self._what(), level, msg, {
            "connected": self.connected, "connects": self.connects, "losses": self.losses,
            "messages": self.published, "events": self.state.events, "axes": len(self.state.axes),
            "buttons": len(self.state.buttons), "unknown_events": self.parser.unknown,
            "rejected_events": self.state.rejected, "backend": self.backend})]
        self.pub_diag.publish(arr)

    def close(self) -> None:
        self._stop.set()
        self.thread.join(timeout=2.0)
        if self.device is not None:
            self.device.close()


main = node_main("joy_driver", __doc__, JoyDriver, parameters=PARAMETERS)


if __name__ == "__main__":
    sys.exit(main())
