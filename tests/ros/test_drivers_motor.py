"""motor_driver over DDS against four emulated boards on real pseudo-terminals."""

from __future__ import annotations

import math
import random
import time

import pytest
from drivers_fakes import MotorBoardSim, PtyDevice
from ros_harness import actuator_command, python_node, spinning_node, wait_for

from b2p2_core.protocols import motor_board as mb

JOINTS = ["left_track_joint", "right_track_joint", "front_joint", "elongation_joint"]
R = 0.06


def start_rig(tmp_path, processes, *params: str):
    devs = [PtyDevice(tmp_path / f"motor_{j}") for j in JOINTS]
    sims = [MotorBoardSim(d, j) for d, j in zip(devs, JOINTS)]
    for s in sims:
        s.start()
    ports = "[" + ",".join(str(d.link) for d in devs) + "]"
    proc = processes.start(python_node("b2p2_control.nodes.motor_driver", "--ros-args", "-p", f"ports:={ports}",
                                       "-p", "reconnect_period:=0.1", "-p", "command_timeout:=0.5",
                                       "-p", "reply_timeout:=0.03", *params), name="motor_driver")
    return devs, sims, proc


def stop_rig(devs, sims) -> None:
    for s in sims:
        s.stop()
    for d in devs:
        d.close()


@pytest.fixture
def rig(tmp_path, processes):
    devs, sims, proc = start_rig(tmp_path, processes)
    yield devs, sims, proc
    stop_rig(devs, sims)


class Rig:
    def __init__(self, node) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState

        from b2p2_msgs.msg import ActuatorCommand, MotorBoardStatus

        self.js: list = []
        self.status: list = []
        self.diag: list = []
        node.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, 10)
        node.create_subscription(JointState, "joint_states", self.js.append, 10)
        node.create_subscription(MotorBoardStatus, "motors/status", self.status.append, 10)
        self.pub = node.create_publisher(ActuatorCommand, "actuators/command", 10)

    def command(self, **modes) -> None:
        self.pub.publish(actuator_command(**modes))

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

    def board_diag(self, joint: str, key: str) -> int | None:
        """The last /diagnostics value ``key`` of the board of ``joint``."""
        for arr in reversed(self.diag):
            for st in arr.status:
                if st.name == f"motor_driver: {joint}":
                    return next((int(kv.value) for kv in st.values if kv.key == key), None)
        return None

    def board_level(self, joint: str) -> bytes | None:
        for arr in reversed(self.diag):
            for st in arr.status:
                if st.name == f"motor_driver: {joint}":
                    return st.level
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


def test_garbage_on_every_reply_line_node_keeps_publishing_and_recovers(tmp_path, processes):
    """All four boards' reply lines damaged (drivers_fakes.MotorBoardSim.noisy: before every
    reply 1..3 chunks of random bytes, high-bit bytes, replies at a wrong baud rate,
    truncated replies, wrong checksums, bursts of late replies, NUL/CR/LF storms, over-long
    lines, +ERR:?, mutated replies; 8 % of the replies lost, 3 % sealed but malformed) while
    the tracks and joints are commanded: joint_states keeps coming with the commanded
    values, every board's rejection counters grow (motors/status errors, /diagnostics),
    the node stays responsive; when the garbage stops the counters freeze, every board is
    OK again and new commands still take effect."""
    devs, sims, proc = start_rig(tmp_path, processes, "-p", "rate:=50.0", "-p", "reply_timeout:=0.1",
                                 "-p", "lost_after:=3", "-p", "feedback_timeout:=0.5")
    V, P = mb.MODE_VELOCITY, mb.MODE_POSITION
    try:
        with spinning_node("motor_test") as (node, spin):
            r = Rig(node)
            target = {"v": 0.2}

            def commanding(cond):
                def c():
                    r.command(left_track_joint=(V, target["v"]), right_track_joint=(V, -target["v"]),
                              front_joint=(P, 0.3), elongation_joint=(P, 0.1))
                    return cond()
                return c

            def all_fresh(m=None) -> bool:
                m = m or (r.js[-1] if r.js else None)
                return m is not None and set(m.name) == set(JOINTS)

            def tracking() -> bool:
                j, f = r.joint("left_track_joint"), r.joint("front_joint")
                return all_fresh() and j is not None and abs(j[1] - target["v"] / R) < 1e-3 and \
                    f is not None and abs(f[0] - 0.3) < 1e-3

            wait_for(commanding(lambda: bool(r.status) and r.status[-1].connected and tracking() and
                                r.board_diag("left_track_joint", "errors") is not None), 30,
                     lambda t: spin(0.02), "boards answering, commands tracked")
            base = {j: r.motor(j).errors for j in JOINTS}
            rec0 = {j: r.board_diag(j, "recovered_replies") for j in JOINTS}
            for i, s in enumerate(sims):
                s.noise_rng = random.Random(100 + i)
                s.noisy.set()
            n_js, t0 = len(r.js), time.monotonic()

            def damaged_enough() -> bool:
                return all(r.motor(j).errors > base[j] + 40 and (r.board_diag(j, "recovered_replies") or 0) > rec0[j]
                           and (r.board_diag(j, "stale_replies") or 0) > 0 for j in JOINTS) and \
                    all(s.damaged > 100 and s.lost > 3 for s in sims)

            wait_for(commanding(damaged_enough), 40, lambda t: spin(0.02), "garbage rejected and counted on every board",
                     context=lambda: f"errors {[r.motor(j).errors - base[j] for j in JOINTS]} "
                                     f"damaged {[s.damaged for s in sims]}")
            # meanwhile joint_states kept coming, nearly always with all four joints, and right
            during = r.js[n_js:]
            span = time.monotonic() - t0
            print(f"garbage {span:.1f} s: joint_states {len(during)} ({sum(all_fresh(m) for m in during)} with all "
                  f"four), errors +{[r.motor(j).errors - base[j] for j in JOINTS]}, recovered "
                  f"{[r.board_diag(j, 'recovered_replies') for j in JOINTS]}, damaged {[s.damaged for s in sims]}, "
                  f"lost {[s.lost for s in sims]}, timeouts {[r.motor(j).timeouts for j in JOINTS]}")
            assert len(during) > 10 * span, (len(during), span)           # rate 50 Hz: > 20 % of it
            assert sum(all_fresh(m) for m in during) > 0.8 * len(during)
            target["v"] = 0.1                                               # a new command during the garbage
            wait_for(commanding(tracking), 20, lambda t: spin(0.02), "new command tracked through the garbage")
            assert all((r.board_diag(j, "malformed_replies") or 0) + (r.board_diag(j, "overlong_lines") or 0) > 0
                       for j in JOINTS)
            assert all(r.board_diag(j, "internal_errors") == 0 for j in JOINTS)
            assert proc.alive()
            from rcl_interfaces.srv import GetParameters
            cli = node.create_client(GetParameters, "/motor_driver/get_parameters")
            wait_for(cli.service_is_ready, 10, spin, "parameter service")
            fut = cli.call_async(GetParameters.Request(names=["rate"]))
            wait_for(fut.done, 10, spin, "parameter reply during the garbage")
            assert fut.result().values[0].double_value == 50.0

            # the garbage stops: counters freeze, every board OK, new commands still tracked
            for s in sims:
                s.noisy.clear()
            hist: list = []

            def settled() -> bool:
                if not r.status:
                    return False
                st = r.status[-1]
                t = st.header.stamp.sec + 1e-9 * st.header.stamp.nanosec
                if not hist or hist[-1][0] != t:
                    hist.append((t, tuple(m.errors for m in st.motors), st.connected))
                recent = [h for h in hist if h[0] >= t - 1.0]
                return hist[0][0] <= t - 1.0 and len(recent) >= 5 and len({h[1] for h in recent}) == 1 and \
                    all(h[2] for h in recent) and all(r.board_level(j) == b"\x00" for j in JOINTS)

            wait_for(commanding(settled), 30, lambda t: spin(0.02), "counters frozen, all boards OK",
                     context=lambda: f"last {hist[-3:]} levels {[r.board_level(j) for j in JOINTS]}")
            target["v"] = -0.15
            wait_for(commanding(tracking), 10, lambda t: spin(0.02), "commands tracked after the garbage")
            assert all(r.board_diag(j, "internal_errors") == 0 for j in JOINTS)
            assert proc.alive()
    finally:
        stop_rig(devs, sims)
