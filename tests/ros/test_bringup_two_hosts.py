"""Operator station on another host: joystick + teleop on one, the robot's nodes on the other.

Two hosts are network namespaces joined by a veth link (tests/netns.py); DDS is forced onto
UDPv4 (no shared memory shortcut) with subnet discovery, as between two machines. The
joystick is the joy_driver reading real js_event structs from a FIFO stand-in.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest
from netns import netns_available, two_hosts
from ros_harness import ROOT, wait_for

sys.path.insert(0, str(Path(__file__).resolve().parent))
from drivers_fakes import FifoJoystick  # noqa: E402

reason = netns_available()
pytestmark = pytest.mark.skipif(bool(reason), reason=reason or "")
HERE = Path(__file__).resolve().parent
CONFIG = ROOT / "b2p2_control" / "config"


def _tracks(lines: list[str]) -> list[tuple[float, float, float]]:
    out = []
    for line in lines:
        parts = line.split()
        if len(parts) == 3:
            try:
                out.append((float(parts[0]), float(parts[1]), float(parts[2])))
            except ValueError:
                pass
    return out


def test_joystick_on_the_operator_host_drives_the_robot_host(processes, tmp_path):
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
    py = sys.executable
    with two_hosts() as (operator, robot):
        fifo = tmp_path / "js0"
        js = FifoJoystick(fifo)
        observer = processes.start(robot.argv([py, str(HERE / "observe_actuators.py")]), name="observer", env=env)
        processes.start(robot.argv([py, "-m", "b2p2_control.nodes.joint_plant"]), name="joint_plant", env=env)
        processes.start(robot.argv([py, "-m", "b2p2_control.nodes.tension_servo"]), name="tension_servo", env=env)
        joy = processes.start(operator.argv([py, "-m", "b2p2_control.nodes.joy_driver", "--ros-args",
                                             "-p", f"dev:={fifo}"]), name="joy_driver", env=env)
        teleop = processes.start(operator.argv([py, "-m", "b2p2_control.nodes.teleop", "--ros-args",
                                                "--params-file", str(CONFIG / "teleop_xbox.yaml")]),
                                 name="teleop", env=env)
        js.plug(timeout=60)
        lines = lambda: observer.output().splitlines()  # noqa: E731
        wait_for(lambda: len(_tracks(lines())) > 10, timeout=60, what="actuator commands on the robot host")
        assert all(abs(l) < 1e-9 and abs(r) < 1e-9 for _, l, r in _tracks(lines())), "tracks moved unasked"

        # The teleop reads the joystick at rest before the deadman is held: a first Joy with the
        # deadman already held (its Joy subscription matched late) would rightly ask for a fresh press.
        wait_for(lambda: "joystick in use" in teleop.output(), timeout=60, what="teleop reading the joystick")
        # Hold the deadman (LB = button 4) and push the left stick forward: the robot drives.
        js.button(4, True)
        t_push = time.time()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            js.axis(1, -32767)  # stick up: the joy convention makes it +1.0 -> forward
            if any(t > t_push and l > 0.1 and r > 0.1 for t, l, r in _tracks(lines())):
                break
            time.sleep(0.05)  # the operator's hand: events at 20 Hz
        moving = [(t, l, r) for t, l, r in _tracks(lines()) if t > t_push and l > 0.1 and r > 0.1]
        assert moving, (f"the operator's joystick never reached the robot's motors\njoy_driver: {joy.output()[-2000:]}"
                        f"\nteleop: {teleop.output()[-2000:]}\nrobot host: {lines()[-5:]}")
        first = moving[0][0] - t_push

        # The operator host vanishes (its processes killed): the robot stops by itself.
        t_loss = time.time()
        for p in processes.items:
            if p.argv[:4] == operator.argv([])[:4]:
                p.stop(sig=9)
        wait_for(lambda: any(t > t_loss and abs(l) < 1e-9 and abs(r) < 1e-9 for t, l, r in _tracks(lines())),
                 timeout=10, what="tracks stopped after the operator host was lost")
        stop = min(t for t, l, r in _tracks(lines()) if t > t_loss and abs(l) < 1e-9 and abs(r) < 1e-9) - t_loss
        late = [x for x in _tracks(lines()) if x[0] > t_loss + stop + 0.2 and (abs(x[1]) > 1e-9 or abs(x[2]) > 1e-9)]
        assert not late, "the last command was repeated after the stop"
        print(f"two hosts: joystick -> robot motors {first * 1000:.0f} ms; operator lost -> tracks stopped {stop * 1000:.0f} ms")
