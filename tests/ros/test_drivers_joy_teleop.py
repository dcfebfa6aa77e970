"""joy_driver + teleop over DDS, fed real js_event structs through a FIFO stand-in.

For each gamepad mapping (config/teleop_xbox.yaml, config/teleop_ps4.yaml): trigger rest
values from the start, deadman, turbo, front part, relaxed elongation, mode switch,
e-stop, climber engage, and the safety cases (enable release, joystick loss, Joy
silence): exactly one zero command, never a repeat. Also: the no-device warning and
hot-plug, the evdev backend, TwistStamped, the front part's position mode, run-time
parameters.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time

import pytest
from drivers_fakes import FifoJoystick
from ros_harness import ROOT, python_node, spinning_node, wait_for

CONFIG = ROOT / "b2p2_control" / "config"
MAPPINGS = {  # name: (file, enable, turbo, estop, release, toggle, engage, n_buttons, descend)
    "xbox": ("teleop_xbox.yaml", 4, 5, 1, 0, 3, 7, 11, 8),
    "ps4": ("teleop_ps4.yaml", 4, 5, 1, 0, 2, 9, 13, 10),
}


class Graph:
    def __init__(self, node) -> None:
        from geometry_msgs.msg import Twist
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Joy
        from std_msgs.msg import Bool

        from b2p2_msgs.msg import FrontPartCommand
        from b2p2_msgs.srv import EngageClimber

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.twist: list = []
        self.twist_t: list[float] = []
        self.front: list = []
        self.joy: list = []
        self.estop: list = []
        self.engage: list = []
        self.directions: list = []  # EngageClimber direction of each request
        self.refuse = False  # the stand-in climber refuses engage requests
        node.create_subscription(Twist, "cmd_vel", self._on_twist, 10)
        node.create_subscription(FrontPartCommand, "front_part/command", self.front.append, 10)
        node.create_subscription(Joy, "joy", self.joy.append, 10)
        node.create_subscription(Bool, "emergency_stop", lambda m: self.estop.append(m.data), latched)

        def serve(req, res):
            self.engage.append((req.engage, req.source))
            self.directions.append(req.direction)
            res.success = not (self.refuse and req.engage)
            res.message = "test climber" if res.success else "test climber: refused"
            return res

        node.create_service(EngageClimber, "stair_climber/engage", serve)

    def _on_twist(self, m) -> None:
        self.twist.append(m)
        self.twist_t.append(time.monotonic())


def observe(spin, seconds: float) -> None:
    """Keep spinning for a while (to check that nothing more arrives)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        spin(0.02)


def start(processes, tmp_path, mapping: str, extra: tuple[str, ...] = ()):
    """joy_driver on a FIFO joystick (not plugged yet) and teleop with ``mapping``'s shipped file."""
    fifo = tmp_path / "js0"
    os.mkfifo(fifo)
    joyp = processes.start(python_node("b2p2_control.nodes.joy_driver", "--ros-args", "-p", f"dev:={fifo}",
                                       "-p", "reconnect_period:=0.05"), name="joy_driver")
    tele = processes.start(python_node("b2p2_control.nodes.teleop", "--ros-args", "--params-file",
                                       str(CONFIG / MAPPINGS[mapping][0]), *extra), name="teleop")
    return FifoJoystick(fifo, n_buttons=MAPPINGS[mapping][7]), joyp, tele


@pytest.mark.parametrize("mapping", sorted(MAPPINGS))
def test_mapping_and_safety_cases(mapping, processes, tmp_path):
    from b2p2_msgs.srv import EngageClimber

    _, enable, turbo, estop, release, toggle, engage, nb, descend = MAPPINGS[mapping]
    js, joyp, tele = start(processes, tmp_path, mapping)
    with spinning_node("teleop_test") as (node, spin):
        g = Graph(node)
        js.plug()
        wait_for(lambda: g.joy, 30, spin, "first Joy")
        first = g.joy[0]
        assert len(first.axes) == 8 and len(first.buttons) == nb
        assert first.axes[2] == 1.0 and first.axes[5] == 1.0       # triggers at rest from the very first message
        wait_for(lambda: tele.alive() and node.count_publishers("cmd_vel") > 0, 20, spin, "teleop up")
        observe(spin, 0.3)
        assert g.twist == []                                      # no enable: no command at all

        # deadman + left stick up -> 0.5 m/s; stick left -> +yaw
        js.axis(1, -32767)
        js.axis(0, -16384)
        js.button(enable, True)
        wait_for(lambda: g.twist and g.twist[-1].linear.x == pytest.approx(0.5), 10, spin, "0.5 m/s forward")
        wait_for(lambda: g.twist[-1].angular.z > 0.4, 10, spin, "turn left")
        # turbo
        js.button(turbo, True)
        wait_for(lambda: g.twist[-1].linear.x == pytest.approx(1.5), 10, spin, "turbo 1.5 m/s")
        js.button(turbo, False)
        # front part: right stick up -> theta rate +0.8 rad/s
        js.axis(4, -32767)
        wait_for(lambda: g.front and g.front[-1].theta_rate == pytest.approx(0.8), 10, spin, "theta rate")
        assert g.front[-1].command_type == 1 and g.front[-1].source == "teleop" and g.front[-1].elongation_rate == 0.0
        js.axis(4, 0)
        # relaxed mode switch, then elongation rate (stick right -> +0.04 m/s)
        js.button(toggle, True)
        js.button(toggle, False)
        wait_for(lambda: g.front[-1].mode == 2, 10, spin, "relaxed mode")
        js.axis(3, 32767)
        wait_for(lambda: g.front[-1].elongation_rate == pytest.approx(0.04), 10, spin, "elongation rate")
        js.axis(3, 0)

        # release enable: exactly one zero command, then silence although Joy keeps coming (autorepeat)
        js.button(enable, False)
        wait_for(lambda: g.twist[-1].linear.x == 0.0 and g.twist[-1].angular.z == 0.0, 10, spin, "zero command")
        n = len(g.twist)
        n_joy = len(g.joy)
        wait_for(lambda: len(g.joy) > n_joy + 5, 10, spin, "Joy still streaming (autorepeat)")
        assert len(g.twist) == n                                    # ... and no further command
        assert g.front[-1].theta_rate == 0.0 and g.front[-1].elongation_rate == 0.0

        # e-stop (latched), release only with enable held
        js.button(estop, True)
        js.button(estop, False)
        wait_for(lambda: g.estop and g.estop[-1] is True, 10, spin, "e-stop on")
        js.button(release, True)
        js.button(release, False)
        observe(spin, 0.2)
        assert g.estop[-1] is True
        js.button(enable, True)
        js.button(release, True)
        wait_for(lambda: g.estop[-1] is False, 10, spin, "e-stop released")
        js.button(release, False)

        # engage the climber through the service
        n_tw = len(g.twist)
        js.button(engage, True)
        wait_for(lambda: g.engage and g.engage[-1] == (True, "teleop"), 10, spin, "engage request")
        # the stick is still forward: one motion command, then the single hand-over zero
        wait_for(lambda: len(g.twist) > n_tw and g.twist[-1].linear.x == 0.0, 10, spin, "hand-over zero")
        js.button(engage, False)
        js.button(enable, False)                                    # deadman released while climbing
        wait_for(lambda: g.engage[-1] == (False, "teleop"), 10, spin, "disengage on release")
        assert g.directions[-2] == EngageClimber.Request.DIRECTION_UP

        # engage to descend: its own button, the same service with DIRECTION_DOWN
        n_eng = len(g.engage)
        js.button(enable, True)
        js.button(descend, True)
        wait_for(lambda: len(g.engage) > n_eng and g.engage[-1] == (True, "teleop"), 10, spin, "descend request")
        assert g.directions[-1] == EngageClimber.Request.DIRECTION_DOWN
        js.button(descend, False)
        js.button(enable, False)
        wait_for(lambda: g.engage[-1] == (False, "teleop"), 10, spin, "disengage on release")

        # joystick loss while commanding: one zero command, then nothing
        n_tw = len(g.twist)
        js.button(enable, True)
        js.axis(1, -32767)
        wait_for(lambda: len(g.twist) > n_tw and g.twist[-1].linear.x > 0.4, 10, spin, "moving again")
        t_loss = js.unplug()
        wait_for(lambda: g.twist[-1].linear.x == 0.0, 10, spin, "stop on joystick loss")
        k = len(g.twist) - 1
        assert g.twist_t[k] >= t_loss                               # latency figures: bench_teleop_stop.py
        observe(spin, 0.7)                                          # past joy_timeout too
        assert len(g.twist) == k + 1

        # hot-plug: the pad comes back, state re-read from the init burst, nothing moves until enabled
        n_joy = len(g.joy)
        js.plug()
        wait_for(lambda: len(g.joy) > n_joy, 20, spin, "Joy after replug")
        assert g.joy[n_joy].axes[1] == 0.0 and g.joy[n_joy].axes[2] == 1.0
        observe(spin, 0.2)
        assert len(g.twist) == k + 1
        assert joyp.alive() and tele.alive()

        # a refused engage after accepted ones: a warning, and teleop goes on
        g.refuse = True
        n_engage = len(g.engage)
        js.button(enable, True)
        js.button(engage, True)
        wait_for(lambda: len(g.engage) > n_engage and "stair climber engage: test climber: refused" in tele.output(),
                 10, spin, "the refusal logged")
        js.button(engage, False)
        js.button(enable, False)
        observe(spin, 0.3)
        assert tele.alive() and "Traceback" not in tele.output()


@pytest.mark.parametrize("mapping", sorted(MAPPINGS))
def test_joy_silence_timeout(mapping, processes, tmp_path):
    """joy_driver killed (no 'lost' message, Joy just stops): one zero command after
    joy_timeout, then nothing; for each shipped mapping."""
    _, enable, _, _, _, _, _, nb, _ = MAPPINGS[mapping]
    js, joyp, tele = start(processes, tmp_path, mapping)
    with spinning_node("teleop_test") as (node, spin):
        g = Graph(node)
        js.plug()
        wait_for(lambda: g.joy and node.count_publishers("cmd_vel") > 0, 30, spin, "graph up")
        js.button(enable, True)
        js.axis(1, -32767)
        wait_for(lambda: g.twist and g.twist[-1].linear.x == pytest.approx(0.5), 10, spin, "moving")
        os.killpg(joyp.pid, signal.SIGKILL)                          # the driver dies: no 'lost' message
        t_kill = time.monotonic()
        wait_for(lambda: g.twist[-1].linear.x == 0.0, 10, spin, "stop on Joy silence")
        dt = g.twist_t[-1] - t_kill
        assert dt > 0.3                    # not before joy_timeout (0.5 s) minus the last Joy's age (autorepeat 20 Hz)
        n = len(g.twist)
        observe(spin, 0.5)
        assert len(g.twist) == n
        assert g.twist[-1].angular.z == 0.0 and g.front and g.front[-1].theta_rate == 0.0
        assert tele.alive()


def test_no_device_warning_and_hot_plug(processes, tmp_path):
    """No device: a clear warning, the node keeps running and picks the device up when it appears."""
    missing = tmp_path / "js7"
    p = processes.start(python_node("b2p2_control.nodes.joy_driver", "--ros-args", "-p", f"dev:={missing}",
                                    "-p", "reconnect_period:=0.05", "-r", "__node:=joy2", "-r", "joy:=joy2"),
                        name="joy2")
    wait_for(lambda: "no joystick found" in p.output(), 20, None, "warning")
    assert str(missing) in p.output() and p.alive()
    with spinning_node("teleop_test2") as (node, spin):
        from sensor_msgs.msg import Joy
        got: list = []
        node.create_subscription(Joy, "joy2", got.append, 10)
        js2 = FifoJoystick(missing)
        js2.plug()
        wait_for(lambda: got, 20, spin, "hot-plugged device publishes")
        assert got[0].axes[2] == 1.0


def test_evdev_backend_stand_in(processes, tmp_path):
    """backend:=evdev reading struct input_event from a FIFO: joydev numbering, trigger rest +1."""
    from b2p2_core.joystick.evdev_map import ABS_RZ, ABS_Y, BTN_TL
    from b2p2_core.joystick.events import EV_ABS, EV_KEY, EV_SYN, InputEvent

    fifo = tmp_path / "event5"
    os.mkfifo(fifo)
    p = processes.start(python_node("b2p2_control.nodes.joy_driver", "--ros-args", "-p", f"dev:={fifo}",
                                    "-p", "backend:=evdev", "-p", "reconnect_period:=0.05"), name="joy_evdev")
    with spinning_node("evdev_test") as (node, spin):
        from sensor_msgs.msg import Joy
        got: list = []
        node.create_subscription(Joy, "joy", got.append, 10)
        box: dict = {}
        t = threading.Thread(target=lambda: box.setdefault("fd", os.open(fifo, os.O_WRONLY)), daemon=True)
        t.start()
        t.join(20)
        fd = box["fd"]
        syn = InputEvent(1, 0, EV_SYN, 0, 0).pack()
        os.write(fd, syn)
        wait_for(lambda: got, 20, spin, "first Joy")
        assert len(got[0].axes) == 8 and len(got[0].buttons) == 11
        assert got[0].axes[2] == 1.0 and got[0].axes[5] == 1.0 and got[0].axes[1] == 0.0
        os.write(fd, InputEvent(1, 1, EV_ABS, ABS_Y, -32768).pack() + InputEvent(1, 1, EV_ABS, ABS_RZ, 255).pack()
                 + InputEvent(1, 1, EV_KEY, BTN_TL, 1).pack() + syn)
        wait_for(lambda: got[-1].axes[1] == 1.0 and got[-1].axes[5] == -1.0 and got[-1].buttons[4] == 1, 10, spin,
                 "events mapped like joydev")
        os.close(fd)
        assert p.alive()


def test_stamped_twist_and_runtime_parameters(processes):
    """Any Joy publisher works; publish_stamped_twist; scales changed at run time; bad values refused."""
    tele = processes.start(python_node("b2p2_control.nodes.teleop", "--ros-args", "--params-file",
                                       str(CONFIG / "teleop_ps4.yaml"), "-p", "publish_stamped_twist:=true",
                                       "-p", "front_command:=position", "-p", "scale_front:=0.5",
                                       "-p", "front_offset:=0.1"),
                           name="teleop")
    with spinning_node("stamped_test") as (node, spin):
        from geometry_msgs.msg import TwistStamped
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters
        from sensor_msgs.msg import Joy

        from b2p2_msgs.msg import FrontPartCommand

        got: list = []
        front: list = []
        node.create_subscription(TwistStamped, "cmd_vel", got.append, 10)
        node.create_subscription(FrontPartCommand, "front_part/command", front.append, 10)
        pub = node.create_publisher(Joy, "joy", 10)
        buttons = [0] * 13

        def send(ly: float, enable: bool, ry: float = 0.0) -> None:
            b = list(buttons)
            b[4] = int(enable)
            pub.publish(Joy(axes=[0.0, ly, 1.0, 0.0, ry, 1.0, 0.0, 0.0], buttons=b))

        def moving(speed):
            def c():
                send(1.0, True)
                return bool(got) and got[-1].twist.linear.x == pytest.approx(speed)
            return c

        wait_for(moving(0.5), 30, spin, "stamped command")
        assert got[-1].header.frame_id == "base_link"
        # front part in position mode: theta = front_offset + axis * scale_front (rad), l kept (tensioned)
        def theta(value):
            def c():
                send(1.0, True, ry=0.6)
                return bool(front) and front[-1].command_type == FrontPartCommand.COMMAND_POSITION and \
                    front[-1].theta == pytest.approx(value)
            return c

        wait_for(theta(0.1 + 0.6 * 0.5), 10, spin, "theta position set-point")
        assert math.isnan(front[-1].elongation) and front[-1].theta_rate == 0.0 and front[-1].source == "teleop"
        cli = node.create_client(SetParameters, "/teleop/set_parameters")
        wait_for(cli.service_is_ready, 10, spin, "parameter service")

        def set_param(name, value):
            v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value) if isinstance(value, str) \
                else ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
            fut = cli.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=v)]))
            wait_for(fut.done, 10, spin, "set_parameters reply")
            return fut.result().results[0]

        assert set_param("scale_linear.x", 0.25).successful
        wait_for(moving(0.25), 10, spin, "new scale in force")
        assert not set_param("joy_timeout", -1.0).successful            # out of its range: refused
        assert not set_param("frame", "odom").successful                 # read at start-up only: read-only
        send(0.0, False)
        wait_for(lambda: got[-1].twist.linear.x == 0.0, 10, spin, "zero on release")
        # ... and the front part holds (a zero rate, not the last position set-point repeated)
        wait_for(lambda: front[-1].command_type == FrontPartCommand.COMMAND_RATE, 10, spin, "front part holds")
        assert front[-1].theta_rate == 0.0 and math.isnan(front[-1].theta)
        assert tele.alive()
