"""motor_driver over DDS against four emulated boards on real pseudo-terminals."""

from __future__ import annotations

import math

import pytest
from ros_harness import python_node, spinning_node, wait_for

from b2p2_core.protocols import motor_board as mb

from drivers_fakes import MotorBoardSim, PtyDevice

JOINTS = ["left_track_joint", "right_track_joint", "front_joint", "elongation_joint"]
R = 0.06


@pytest.fixture
def rig(tmp_path, processes):
    devs = [PtyDevice(tmp_path / f"motor_{j}") for j in JOINTS]
    sims = [MotorBoardSim(d, j) for d, j in zip(devs, JOINTS)]
    for s in sims:
        s.start()
    ports = "[" + ",".join(str(d.link) for d in devs) + "]"
    proc = processes.start(python_node("b2p2_control.nodes.motor_driver", "--ros-args", "-p", f"ports:={ports}",
                                       "-p", "reconnect_period:=0.1", "-p", "command_timeout:=0.5",
                                       "-p", "reply_timeout:=0.03"), name="motor_driver")
    yield devs, sims, proc
    for s in sims:
        s.stop()
    for d in devs:
        d.close()


class Rig:
    def __init__(self, node) -> None:
        from b2p2_msgs.msg import ActuatorCommand, MotorBoardStatus
        from sensor_msgs.msg import JointState

        from diagnostic_msgs.msg import DiagnosticArray

        self.js: list = []
        self.status: list = []
        self.diag: list = []
        node.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, 10)
        node.create_subscription(JointState, "joint_states", self.js.append, 10)
        node.create_subscription(MotorBoardStatus, "motors/status", self.status.append, 10)
        self.pub = node.create_publisher(ActuatorCommand, "actuators/command", 10)

    def command(self, **modes) -> None:
        from b2p2_msgs.msg import ActuatorCommand, MotorCommand

        msg = ActuatorCommand()
        for name, (mode, sp) in modes.items():
            msg.motors.append(MotorCommand(name=name, mode=mode, setpoint=float(sp), velocity_limit=0.0))
        self.pub.publish(msg)

    def joint(self, name: str):
        for m in reversed(self.js[-8:]):
            if name in m.name:
                i = list(m.name).index(name)
                return m.position[i], m.velocity[i]
        return None

    def diag_value(self, key: str) -> int | None:
        """The last /diagnostics value ``key`` of the motor driver (the same in every board status)."""
        for arr in reversed(self.diag):
            for st in arr.status:
                if st.name.startswith("motor_driver:"):
                    for kv in st.values:
                        if kv.key == key:
                            return int(kv.value)
        return None

    def motor(self, name: str):
        return next(m for m in self.status[-1].motors if m.name == name) if self.status else None


def test_commands_become_at_and_feedback_becomes_joint_states(rig):
    devs, sims, proc = rig
    with spinning_node("motor_test") as (node, spin):
        r = Rig(node)
        wait_for(lambda: r.status and r.status[-1].connected, 30, spin, "all four boards answering")
        assert all(not s.board.state.enabled for s in sims)  # no command yet: disabled
        V, M, P = mb.MODE_VELOCITY, mb.MODE_DISABLED, mb.MODE_POSITION

        def keep_commanding(cond, what):
            def c():
                r.command(left_track_joint=(V, 0.3), right_track_joint=(V, -0.2), front_joint=(P, 0.5),
                          elongation_joint=(P, 0.12))
                return cond()
            wait_for(c, 20, lambda t: spin(0.02), what)

        keep_commanding(lambda: (j := r.joint("left_track_joint")) is not None and abs(j[1] - 0.3 / R) < 1e-3,
                        "left track at 0.3 m/s")
        k = mb.DEFAULT_COUNTS_PER_UNIT
        assert sims[0].board.state.setpoint == round(0.3 * k["left_track_joint"])
        assert sims[1].board.state.setpoint == round(-0.2 * k["right_track_joint"])
        keep_commanding(lambda: (j := r.joint("front_joint")) is not None and abs(j[0] - 0.5) < 1e-3,
                        "front joint at 0.5 rad")
        keep_commanding(lambda: (j := r.joint("elongation_joint")) is not None and abs(j[0] - 0.12) < 1e-4,
                        "elongation at 0.12 m")
        assert r.joint("right_track_joint")[1] == pytest.approx(-0.2 / R, abs=1e-3)
        m = r.motor("front_joint")
        assert m.enabled and m.mode == P and m.faults == 0 and math.isnan(m.current)
        # a NaN set-point is rejected at the door: the board keeps the last good one
        from b2p2_msgs.msg import ActuatorCommand, MotorCommand
        bad = ActuatorCommand(motors=[MotorCommand(name="left_track_joint", mode=V, setpoint=math.nan),
                                      MotorCommand(name="no_such_joint", mode=V, setpoint=1.0)])
        wait_for(lambda: r.diag_value("rejected_commands") == 0, 10, spin, "diagnostics")
        r.pub.publish(bad)
        wait_for(lambda: r.diag_value("rejected_commands") == 2, 10, spin, "NaN and unknown joint rejected")
        assert sims[0].board.state.setpoint in (round(0.3 * k["left_track_joint"]), 0)   # not NaN, not garbage
        assert r.diag_value("clamped_commands") == 0
        # command timeout: tracks stop, joints hold (never repeat a stale set-point)
        wait_for(lambda: sims[0].board.state.setpoint == 0 and sims[2].board.state.mode == mb.MODE_HOLD, 5, spin,
                 "stale command -> stop and hold")
        # explicit disable
        r.command(left_track_joint=(M, 0), right_track_joint=(M, 0), front_joint=(M, 0), elongation_joint=(M, 0))
        wait_for(lambda: all(not s.board.state.enabled for s in sims), 5, spin, "all disabled")
        assert proc.alive()


def test_position_setpoints_clamped_to_joint_limits(rig):
    """front_joint / elongation_joint position set-points beyond b2p2.yaml's limits: clamped, counted."""
    from b2p2_core.robot import load_robot

    devs, sims, proc = rig
    robot = load_robot()
    k = mb.DEFAULT_COUNTS_PER_UNIT
    P, V = mb.MODE_POSITION, mb.MODE_VELOCITY
    with spinning_node("motor_test") as (node, spin):
        r = Rig(node)
        wait_for(lambda: r.status and r.status[-1].connected and r.diag_value("clamped_commands") == 0, 30, spin,
                 "boards answering")

        def commanding(front, elong, cond, what):
            def c():
                r.command(left_track_joint=(V, 0.0), right_track_joint=(V, 0.0), front_joint=(P, front),
                          elongation_joint=(P, elong))
                return cond()
            wait_for(c, 20, lambda t: spin(0.02), what)

        commanding(5.0, -0.3, lambda: sims[2].board.state.setpoint == round(robot.front.upper * k["front_joint"]) and
                   sims[3].board.state.setpoint == round(robot.elongation.lower * k["elongation_joint"]),
                   "clamped to the upper front / lower elongation limits")
        commanding(-5.0, 1.0, lambda: sims[2].board.state.setpoint == round(robot.front.lower * k["front_joint"]) and
                   sims[3].board.state.setpoint == round(robot.elongation.upper * k["elongation_joint"]),
                   "clamped to the lower front / upper elongation limits")
        wait_for(lambda: (r.diag_value("clamped_commands") or 0) >= 4, 5, spin, "clamps counted in /diagnostics")
        commanding(0.3, 0.1, lambda: sims[2].board.state.setpoint == round(0.3 * k["front_joint"]) and
                   sims[3].board.state.setpoint == round(0.1 * k["elongation_joint"]), "within the limits")
        d = len(r.diag)
        wait_for(lambda: len(r.diag) > d + 1, 5, spin, "fresh diagnostics")
        m = r.diag_value("clamped_commands")
        d = len(r.diag)
        commanding(0.3, 0.1, lambda: len(r.diag) > d + 2, "more in-limit commands")
        assert r.diag_value("clamped_commands") == m                      # in-limit set-points are not counted
        assert r.diag_value("rejected_commands") == 0
        assert proc.alive()


def test_faults_timeouts_garbage_and_replug(rig):
    devs, sims, proc = rig
    with spinning_node("motor_test") as (node, spin):
        r = Rig(node)
        wait_for(lambda: r.status and r.status[-1].connected, 30, spin, "boards answering")
        # a fault reported by the board
        sims[2].board.state.faults |= mb.FAULT_OVERCURRENT
        wait_for(lambda: r.motor("front_joint").faults & mb.FAULT_OVERCURRENT, 5, spin, "overcurrent reported")
        sims[2].board.state.faults = 0
        # a silent board: timeouts, retries, communication fault, then recovery
        sims[3].mute.set()
        wait_for(lambda: r.motor("elongation_joint").faults & mb.FAULT_COMMUNICATION and
                 not r.status[-1].connected, 10, spin, "communication fault")
        m = r.motor("elongation_joint")
        assert m.timeouts > 0 and m.retries > 0
        sims[3].mute.clear()
        wait_for(lambda: r.status[-1].connected and r.motor("elongation_joint").faults == 0, 10, spin, "recovered")
        # corrupted replies: rejected and counted
        e0 = r.motor("left_track_joint").errors
        sims[0].garble.set()
        wait_for(lambda: r.motor("left_track_joint").errors > e0 + 5, 10, spin, "garbled replies counted")
        sims[0].garble.clear()
        wait_for(lambda: r.status[-1].connected, 10, spin, "recovered from garbage")
        # unplug / replug the right board behind the same symlink
        devs[1].unplug()
        wait_for(lambda: not r.status[-1].connected, 10, spin, "unplug seen")
        devs[1].replug()
        wait_for(lambda: r.status[-1].connected and r.joint("right_track_joint") is not None, 15, spin, "replugged")
        assert proc.alive()
