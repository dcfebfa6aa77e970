"""Clean shutdown of the real tension_servo and joint_plant nodes over DDS (node_runtime).

SIGINT / SIGTERM: the servo stops its loop, then its last actuators/command holds all four
motors (or keeps them disabled while the emergency stop is engaged), then it exits 0. The
plant logs its counters and exits 0.
"""

from __future__ import annotations

import math
import signal
from pathlib import Path

import pytest
from ros_harness import spinning_node, wait_for

pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parents[2]


from ros_harness import installed_executable as executable  # noqa: E402


def test_signal_sends_a_final_hold_then_exits_cleanly(processes):
    from geometry_msgs.msg import Twist
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Bool

    from b2p2_msgs.msg import ActuatorCommand, FrontPartCommand, MotorCommand

    plant = processes.start([executable("b2p2_control", "joint_plant")], name="joint_plant")
    cfg = str(ROOT / "b2p2_control" / "config" / "tension_servo.yaml")
    four = {"left_track_joint", "right_track_joint", "front_joint", "elongation_joint"}

    with spinning_node("tension_shutdown_test") as (node, spin):
        got: list = []
        reliable = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(ActuatorCommand, "actuators/command", got.append, reliable)
        pub_cmd = node.create_publisher(FrontPartCommand, "front_part/command", 10)
        pub_vel = node.create_publisher(Twist, "cmd_vel", 10)

        def send() -> None:
            pub_cmd.publish(FrontPartCommand(mode=FrontPartCommand.MODE_TENSIONED,
                                             command_type=FrontPartCommand.COMMAND_POSITION, theta=0.2,
                                             elongation=math.nan, source="test"))
            t = Twist()
            t.linear.x = 0.3
            pub_vel.publish(t)

        node.create_timer(0.05, send)

        def modes(msg) -> dict[str, int]:
            return {m.name: m.mode for m in msg.motors}

        pub_stop = None
        for i, (sig, estop) in enumerate([(signal.SIGINT, False), (signal.SIGTERM, False), (signal.SIGINT, True)]):
            servo = processes.start([executable("b2p2_control", "tension_servo"), "--ros-args", "--params-file", cfg],
                                    name=f"tension_servo_{i}")
            got.clear()
            if estop:
                latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
                pub_stop = node.create_publisher(Bool, "emergency_stop", latched)
                pub_stop.publish(Bool(data=True))
                running = {m: MotorCommand.MODE_DISABLED for m in four}
            else:
                running = {"left_track_joint": MotorCommand.MODE_VELOCITY,
                           "right_track_joint": MotorCommand.MODE_VELOCITY,
                           "front_joint": MotorCommand.MODE_POSITION, "elongation_joint": MotorCommand.MODE_POSITION}
            wait_for(lambda: bool(got) and modes(got[-1]) == running, 30.0, spin, f"servo {i} running ({running})")
            n_before = len(got)

            servo.send_signal(sig)
            final = MotorCommand.MODE_DISABLED if estop else MotorCommand.MODE_HOLD
            # The process ends, and the last command received is the final one: all four motors.
            wait_for(lambda: not servo.alive() and len(got) > n_before
                     and modes(got[-1]) == {m: final for m in four}, 15.0, spin,
                     f"final {'DISABLED' if estop else 'HOLD'} command after {sig.name}")
            last = got[-1]
            assert all(m.setpoint == 0.0 and m.velocity_limit == 0.0 for m in last.motors)
            stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in got]
            assert all(b > a for a, b in zip(stamps, stamps[1:]))
            assert servo.stop() == 0, servo.output()[-2000:]
            log = servo.output()
            assert f"{sig.name} received: stopping" in log, log[-2000:]
            assert ("disabled (emergency stop)" if estop else "all four motors hold") in log, log[-2000:]
            assert "Traceback" not in log, log[-2000:]
            if pub_stop is not None:
                pub_stop.publish(Bool(data=False))

    assert plant.alive()
    assert plant.stop(signal.SIGINT) == 0
    out = plant.output()
    assert "SIGINT received: stopping" in out and "joint plant stopped: commands" in out, out[-2000:]
    assert "Traceback" not in out, out[-2000:]
