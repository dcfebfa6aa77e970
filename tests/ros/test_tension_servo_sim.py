"""tension_servo driving the pybullet simulator (direct I/O): no tension event along the motion.

The simulator's own monitor (sim/tension_events, sim/ground_truth.track_perimeter) is an
independent judge of the perimeter: the servo sweeps the front part in tensioned mode, then
pushes C_l to both ends of the band in relaxed mode; the simulator must report neither an
over-stretched nor a derailed track, and the servo no violation.
"""

from __future__ import annotations

import math

import pytest
from ros_harness import python_node, spinning_node
from ros_harness import wait_for as _wait_for

pytest.importorskip("pybullet")


_STATES: list = []


def wait_for(cond, timeout, spin, what):
    """ros_harness.wait_for, with the servo's last state in the failure message."""
    _wait_for(cond, timeout, spin, what, context=lambda: f"last state: {_STATES[-1] if _STATES else None}")


from ros_harness import installed_executable as executable  # noqa: E402


def test_servo_drives_the_simulator_without_tension_events(processes, tmp_path):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from b2p2_core.robot import load_robot
    from b2p2_msgs.msg import FrontPartCommand, GroundTruth, TensionEvent, TensionState

    robot = load_robot()
    processes.start(python_node("b2p2_sim.nodes.sim", "--run-dir", str(tmp_path / "run"), "--ros-args",
                                "-p", "world:=flat", "-p", "direct_io:=true", "-p", "real_time_factor:=1.0",
                                "-p", "serial_devices:=false"), name="sim")
    processes.start([executable("b2p2_control", "tension_servo"), "--ros-args", "-p", "cmd_vel_timeout:=0.0"],
                    name="tension_servo")
    with spinning_node("tension_servo_sim_test") as (node, spin):
        states: list = []
        events: list = []
        perimeters: list = []
        _STATES.clear()
        node.create_subscription(TensionState, "front_part/state", lambda m: (states.append(m), _STATES.append(m)), 50)
        qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(TensionEvent, "sim/tension_events", events.append, qos)
        node.create_subscription(GroundTruth, "sim/ground_truth", lambda m: perimeters.append(m.track_perimeter), 50)
        pub = node.create_publisher(FrontPartCommand, "front_part/command", 10)
        cmd = {"m": FrontPartCommand(mode=FrontPartCommand.MODE_TENSIONED, theta=0.0, elongation=math.nan)}
        node.create_timer(0.05, lambda: pub.publish(cmd["m"]))

        def go(mode, theta, el=math.nan):
            cmd["m"] = FrontPartCommand(mode=mode, command_type=FrontPartCommand.COMMAND_POSITION, theta=theta,
                                        elongation=el, source="test")

        def settled(theta):
            """At θ, the set-points still for the last 20 ticks and the joints on them."""
            if len(states) < 21:
                return False
            s, old = states[-1], states[-21]
            return (not s.holding and abs(s.theta_measured - theta) < 0.01
                    and abs(s.theta_setpoint - old.theta_setpoint) < 1e-6
                    and abs(s.elongation_setpoint - old.elongation_setpoint) < 1e-6
                    and abs(s.elongation_setpoint - s.elongation_measured) < 3e-4)

        wait_for(lambda: states and not states[-1].holding, 60.0, spin, "servo running on the simulator")
        for theta in (1.0, 0.2):
            go(FrontPartCommand.MODE_TENSIONED, theta)
            wait_for(lambda: settled(theta), 30.0, spin, f"tensioned at θ = {theta}")
        go(FrontPartCommand.MODE_RELAXED, 0.6, 0.2)   # top of the band
        wait_for(lambda: settled(0.6) and states[-1].active_limits & TensionState.LIMIT_TRACK_MAX, 30.0, spin,
                 "relaxed, l at the top of the band")
        go(FrontPartCommand.MODE_RELAXED, 0.1, 0.2)   # θ towards 0 shrinks the band: l must lead
        wait_for(lambda: settled(0.1), 30.0, spin, "relaxed, θ lowered along the band edge")
        go(FrontPartCommand.MODE_RELAXED, 0.1, 0.0)   # bottom of the band
        wait_for(lambda: settled(0.1) and states[-1].active_limits & TensionState.LIMIT_TRACK_MIN, 30.0, spin,
                 "relaxed, l at the bottom of the band")
        go(FrontPartCommand.MODE_TENSIONED, 0.5)      # re-tension, then move
        wait_for(lambda: settled(0.5), 30.0, spin, "tensioned again")
        bad = [e for e in events if e.kind in (TensionEvent.OVER_STRETCHED, TensionEvent.DERAILED)]
        assert not bad, [(e.kind, e.perimeter, e.theta, e.elongation) for e in bad]
        assert perimeters and robot.track_min_length <= min(perimeters) and max(perimeters) <= robot.track_max_length
        assert states[-1].violations == 0
        assert max(perimeters) > robot.track_max_length - 0.003  # it did go near the top edge
        assert min(perimeters) < robot.track_min_length + 0.003  # and near the bottom edge
