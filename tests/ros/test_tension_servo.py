"""The real tension_servo node + joint_plant node over DDS.

Commands in (front_part/command, cmd_vel, emergency_stop), joint states from the plant,
actuator commands and state out; the watchdog triggered (silent commands, a frozen plant,
the emergency stop) and recovered; bad input counted, parameters range-checked.
"""

from __future__ import annotations

import math
import signal
import subprocess
from pathlib import Path

import pytest
from ros_harness import spinning_node
from ros_harness import wait_for as _wait_for

pytest.importorskip("rclpy")


_LAST_STATE: list = []


def _last_state() -> str:
    st = _LAST_STATE[-1] if _LAST_STATE else None
    return f"last state: holding={getattr(st, 'holding', None)} reason={getattr(st, 'hold_reason', None)!r}"


def wait_for(cond, timeout, spin, what):
    """ros_harness.wait_for, with the servo's last hold reason in the failure message."""
    _wait_for(cond, timeout, spin, what, context=_last_state)


def executable(pkg: str, exe: str) -> str:
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    assert path.is_file(), f"{path} missing: run ./b2p2 setup"
    return str(path)


def test_help_exits_quickly():
    for exe in ("tension_servo", "joint_plant"):
        # the subprocess timeout bounds "quickly"; no wall-time assertion
        out = subprocess.run([executable("b2p2_control", exe), "--help"], capture_output=True, text=True, timeout=30)
        assert out.returncode == 0 and "usage" in out.stdout


def test_servo_with_plant_over_dds(processes):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool

    from b2p2_core import tension
    from b2p2_core.robot import load_robot
    from b2p2_msgs.msg import ActuatorCommand, FrontPartCommand, MotorCommand, TensionState

    robot = load_robot()
    plant = processes.start([executable("b2p2_control", "joint_plant"), "--ros-args", "-p", "initial_theta:=0.0",
                             "-p", "diagnostics_period:=0.2"],
                            name="joint_plant")
    cfg = str(Path(__file__).resolve().parents[2] / "b2p2_control" / "config" / "tension_servo.yaml")
    servo = processes.start([executable("b2p2_control", "tension_servo"), "--ros-args", "--params-file", cfg,
                             "-p", "diagnostics_period:=0.2"], name="tension_servo")

    with spinning_node("tension_servo_test") as (node, spin):
        got: dict[str, list] = {"cmd": [], "state": [], "joints": [], "diag": []}
        node.create_subscription(ActuatorCommand, "actuators/command", lambda m: got["cmd"].append(m), 50)
        _LAST_STATE.clear()
        node.create_subscription(TensionState, "front_part/state",
                                 lambda m: (got["state"].append(m), _LAST_STATE.append(m)), 50)
        node.create_subscription(JointState, "joint_states", lambda m: got["joints"].append(m), 50)
        node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: got["diag"].append(m), 10)
        pub_cmd = node.create_publisher(FrontPartCommand, "front_part/command", 10)
        pub_vel = node.create_publisher(Twist, "cmd_vel", 10)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pub_stop = node.create_publisher(Bool, "emergency_stop", latched)

        command = {"msg": None, "twist": (0.0, 0.0), "send": True}

        def send():
            if not command["send"]:
                return
            if command["msg"] is not None:
                pub_cmd.publish(command["msg"])
            t = Twist()
            t.linear.x, t.angular.z = command["twist"]
            pub_vel.publish(t)

        node.create_timer(0.05, send)

        def front(mode=FrontPartCommand.MODE_KEEP, theta=math.nan, el=math.nan):
            m = FrontPartCommand(mode=mode, command_type=FrontPartCommand.COMMAND_POSITION, theta=theta,
                                 elongation=el, source="test")
            command["msg"] = m

        def last(kind):
            return got[kind][-1] if got[kind] else None

        def motors():
            c = last("cmd")
            return {m.name: m for m in c.motors} if c else {}

        # 1. Startup: holds until commands and feedback arrive; then runs.
        wait_for(lambda: last("state") is not None, 20.0, spin, "first front_part/state")
        front(FrontPartCommand.MODE_TENSIONED, theta=0.8)
        wait_for(lambda: last("state") and not last("state").holding, 15.0, spin, "servo running")
        wait_for(lambda: abs(last("state").theta_measured - 0.8) < 2e-3, 15.0, spin, "θ at 0.8 rad")
        s = last("state")
        assert s.mode == TensionState.MODE_TENSIONED
        assert s.elongation_measured == pytest.approx(float(tension.tensioned_elongation(robot, 0.8)), abs=1e-3)
        assert s.perimeter == pytest.approx(robot.track_nominal_length, abs=1e-3)
        assert s.violations == 0
        assert set(motors()) == {"left_track_joint", "right_track_joint", "front_joint", "elongation_joint"}
        assert motors()["front_joint"].mode == MotorCommand.MODE_POSITION
        # the plant's joint_states from the same moment on agree (an older one may still be the
        # last the test has received)
        t_state = s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec
        wait_for(lambda: last("joints") is not None and last("joints").header.stamp.sec
                 + 1e-9 * last("joints").header.stamp.nanosec >= t_state, 10.0, spin,
                 "joint_states as recent as the state, seen by the test")
        js = last("joints")
        assert js.position[list(js.name).index("front_joint")] == pytest.approx(0.8, abs=3e-3)

        # actuators/command keeps coming, one per tick, stamps strictly increasing. The rate's
        # regularity is a timing figure, measured by tests/benchmarks/bench_tension_loop.py.
        n0 = len(got["cmd"])
        wait_for(lambda: len(got["cmd"]) >= n0 + 100, 20.0, spin, "100 more actuator commands")
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in got["cmd"][n0:]]
        assert all(b > a for a, b in zip(stamps, stamps[1:])), "actuators/command stamps not strictly increasing"
        # front_part/state at state_rate (20 Hz: one tick in five) while nothing changes
        states = [m for m in got["state"] if stamps[0] <= m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec <= stamps[-1]]
        assert 0.1 <= len(states) / len(stamps) <= 0.35, f"{len(states)} states for {len(stamps)} ticks"

        # 2. cmd_vel → belt speeds.
        command["twist"] = (0.5, 1.0)
        half = 0.5 * robot.track_gauge
        wait_for(lambda: motors()["left_track_joint"].setpoint == pytest.approx(0.5 - half, abs=1e-6), 10.0, spin,
                 "track speeds")
        assert motors()["right_track_joint"].setpoint == pytest.approx(0.5 + half, abs=1e-6)
        assert motors()["left_track_joint"].mode == MotorCommand.MODE_VELOCITY

        # 3. Relaxed mode: C_l = 0 is clamped into the band (track not derailed).
        front(FrontPartCommand.MODE_RELAXED, theta=0.8, el=0.0)
        wait_for(lambda: last("state").mode == TensionState.MODE_RELAXED and
                 last("state").active_limits & TensionState.LIMIT_TRACK_MIN and
                 abs(last("state").elongation_setpoint - last("state").elongation_measured) < 1e-4, 20.0, spin,
                 "relaxed at the band's low edge")
        s = last("state")
        assert s.perimeter >= robot.track_min_length
        assert s.elongation_measured == pytest.approx(s.elongation_band_low, abs=1e-3)

        # 4. Silent command stream: front motors hold, the state says why; recovers.
        command["send"] = False
        wait_for(lambda: last("state").holding and "silent" in last("state").hold_reason, 10.0, spin, "hold (silent)")
        wait_for(lambda: motors()["front_joint"].mode == MotorCommand.MODE_HOLD and
                 motors()["left_track_joint"].mode == MotorCommand.MODE_HOLD, 5.0, spin, "front and tracks hold")
        front(FrontPartCommand.MODE_TENSIONED, theta=0.3)
        command["send"] = True
        wait_for(lambda: not last("state").holding, 10.0, spin, "recovered from silence")
        wait_for(lambda: abs(last("state").theta_measured - 0.3) < 2e-3, 15.0, spin, "θ at 0.3 rad")

        # 5. Frozen plant (stale joint feedback): all four hold; recovers when it comes back.
        plant.send_signal(signal.SIGSTOP)
        try:
            wait_for(lambda: last("state").holding and "joint feedback stale" in last("state").hold_reason, 10.0,
                     spin, "hold (stale feedback)")
            wait_for(lambda: all(m.mode == MotorCommand.MODE_HOLD for m in motors().values()), 5.0, spin,
                     "all four hold")
        finally:
            plant.send_signal(signal.SIGCONT)
        wait_for(lambda: not last("state").holding, 10.0, spin, "recovered from stale feedback")
        front(FrontPartCommand.MODE_TENSIONED, theta=-0.4)
        wait_for(lambda: abs(last("state").theta_measured + 0.4) < 2e-3, 15.0, spin, "θ at -0.4 rad after recovery")

        # 6. Emergency stop: all four disabled until released.
        pub_stop.publish(Bool(data=True))
        wait_for(lambda: all(m.mode == MotorCommand.MODE_DISABLED for m in motors().values()), 10.0, spin, "e-stop")
        wait_for(lambda: last("state").hold_reason.startswith("emergency stop"), 5.0, spin, "e-stop in the state")
        pub_stop.publish(Bool(data=False))
        wait_for(lambda: not last("state").holding, 10.0, spin, "e-stop released")  # noqa

        # 7. Garbage is counted, the node goes on.
        command["msg"] = FrontPartCommand(mode=9, theta=math.inf, source="garbage")

        def rejected():
            for arr in reversed(got["diag"]):
                for st in arr.status:
                    if st.name == "tension_servo: track tension":
                        return int({kv.key: kv.value for kv in st.values}["rejected_commands"])
            return 0

        try:
            wait_for(lambda: rejected() >= 3, 10.0, spin, "rejected commands counted")
        except AssertionError as exc:
            raise AssertionError(f"{exc}; rejected={rejected()}; servo log:\n{servo.output()[-3000:]}") from None
        front(FrontPartCommand.MODE_TENSIONED, theta=0.0)
        wait_for(lambda: abs(last("state").theta_measured) < 2e-3 and not last("state").holding, 15.0, spin,
                 "still running after garbage")
        assert servo.alive() and plant.alive()
        assert last("state").violations == 0

        # 7b. Garbage motor commands reach the plant: counted, reported on /diagnostics, ignored.
        pub_act = node.create_publisher(ActuatorCommand, "actuators/command", 10)
        bad = ActuatorCommand(motors=[MotorCommand(name="no_such_joint", mode=MotorCommand.MODE_HOLD),
                                      MotorCommand(name="front_joint", mode=MotorCommand.MODE_POSITION,
                                                   setpoint=math.nan, velocity_limit=1.0),
                                      MotorCommand(name="front_joint", mode=77)])

        def plant_status():
            for arr in reversed(got["diag"]):
                for st in arr.status:
                    if st.name == "joint_plant: motors":
                        return st
            return None

        def plant_rejected():
            st = plant_status()
            return int({kv.key: kv.value for kv in st.values}["rejected_motor_commands"]) if st else 0

        wait_for(lambda: plant_status() is not None, 10.0, spin, "joint_plant diagnostics")
        assert plant_rejected() == 0
        wait_for(lambda: (pub_act.publish(bad), plant_rejected() >= 3)[1], 10.0, spin,
                 "rejected motor commands in the plant's diagnostics")
        wait_for(lambda: plant_status().level == b"\x01" and "rejected" in plant_status().message, 5.0, spin,
                 "plant diagnostics WARN on rejections")
        assert "rejected motor command" in plant.output()
        wait_for(lambda: abs(last("joints").position[list(last("joints").name).index("front_joint")]) < 3e-3,
                 5.0, spin, "plant still at θ = 0 (garbage ignored)")

        # 8. Parameters: in range accepted, out of range refused.
        client = node.create_client(SetParameters, "tension_servo/set_parameters")
        wait_for(lambda: client.service_is_ready(), 10.0, spin, "parameter service")

        def set_param(name, value):
            req = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
            fut = client.call_async(req)
            wait_for(fut.done, 10.0, spin, "set_parameters answer")
            return fut.result().results[0].successful

        assert set_param("theta_rate_max", 0.5)
        assert not set_param("theta_rate_max", 50.0)
        assert not set_param("perimeter_margin", 0.01)

    assert servo.stop() == 0


def test_a_reading_published_again_is_not_out_of_order(processes):
    """The motor driver publishes its newest readings every period, stamped when the oldest
    of them was taken: until a board answers again, the same reading comes with the same
    stamp. On the wall clock the servo converts stamps with two clock reads whose offset
    jitters by microseconds; a repeated stamp must map to the same measurement time, never
    to an earlier one (counted as out of order, warned about, and the sample dropped)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    cfg = str(Path(__file__).resolve().parents[2] / "b2p2_control" / "config" / "tension_servo.yaml")
    processes.start([executable("b2p2_control", "tension_servo"), "--ros-args", "--params-file", cfg,
                     "-p", "diagnostics_period:=0.2"], name="tension_servo")
    with spinning_node("tension_servo_repeats") as (node, spin):
        diags: list = []
        node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
        pub = node.create_publisher(JointState, "joint_states", 10)
        wait_for(lambda: pub.get_subscription_count() > 0, 20.0, spin, "the servo subscribed to joint_states")

        def counters() -> dict[str, str]:
            for arr in reversed(diags):
                for st in arr.status:
                    if st.name.endswith("track tension"):
                        return {kv.key: kv.value for kv in st.values}
            return {}

        sent = 0
        for _ in range(20):          # 20 readings, each published 10 times with its stamp
            js = JointState(name=["front_joint", "elongation_joint"], position=[0.3, 0.1], velocity=[0.0, 0.0])
            js.header.stamp = node.get_clock().now().to_msg()
            for _ in range(10):
                pub.publish(js)
                sent += 1
                spin(0.005)
        first = len(diags)
        wait_for(lambda: len(diags) > first + 1 and counters(), 10.0, spin, "diagnostics after the last reading")
        c = counters()
        assert int(c["out_of_order_feedback"]) == 0, f"{c['out_of_order_feedback']} of {sent} flagged out of order"
        assert int(c["rejected_feedback"]) == 0 and int(c["unknown_joint_messages"]) == 0
