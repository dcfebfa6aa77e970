"""The simulator node over real DDS: /clock, ground truth, direct I/O, tension events, and
the unchanged driver nodes (motor_driver, sensor_board_driver) against its ptys."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from ros_harness import actuator_command, python_node, spinning_node, wait_for

pytest.importorskip("pybullet")

R = 0.06


def _sim(processes, tmp_path: Path, *params: str, name: str = "sim"):
    args = ["--run-dir", str(tmp_path / "run"), "--ros-args"]
    for p in params:
        args += ["-p", p]
    return processes.start(python_node("b2p2_sim.nodes.sim", *args), name=name)


class Listener:
    def __init__(self, node) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Imu, JointState

        from b2p2_msgs.msg import ActuatorCommand, GroundTruth, TensionEvent

        self.clock: list = []
        self.gt: list = []
        self.js: list = []
        self.ev: list = []
        self.imu: list = []
        self.diag: list = []  # DiagnosticStatus "b2p2_sim: simulation", oldest first
        node.create_subscription(Clock, "/clock", lambda m: self.clock.append(m.clock.sec + 1e-9 * m.clock.nanosec), 100)
        node.create_subscription(GroundTruth, "sim/ground_truth", self.gt.append, 50)
        node.create_subscription(JointState, "joint_states", self.js.append, 50)
        node.create_subscription(Imu, "imu/chassis", self.imu.append, qos_profile_sensor_data)
        qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(TensionEvent, "sim/tension_events", self.ev.append, qos)
        from diagnostic_msgs.msg import DiagnosticArray

        node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: self.diag.extend(
            s for s in m.status if s.name == "b2p2_sim: simulation"), 20)
        self.pub = node.create_publisher(ActuatorCommand, "actuators/command", 10)

    def command(self, **motors) -> None:
        self.pub.publish(actuator_command(**motors))

    def diag_values(self, k: int = -1) -> dict[str, str]:
        return {kv.key: kv.value for kv in self.diag[k].values} if self.diag else {}

    def drive(self, v: float) -> None:
        from b2p2_msgs.msg import MotorCommand

        self.command(left_track_joint=(MotorCommand.MODE_VELOCITY, v), right_track_joint=(MotorCommand.MODE_VELOCITY, v))


def _t(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def test_direct_io_clock_ground_truth_and_speed(processes, tmp_path) -> None:
    # command_timeout 5 s of sim time = 2.5 s wall at real_time_factor 2: the probe re-sends the
    # drive command from its own (wall-clock) loop, which a loaded machine can starve for a
    # while; a timeout inside the speed window would stop and restart the tracks.
    proc = _sim(processes, tmp_path, "world:=flat", "direct_io:=true", "real_time_factor:=2.0", "serial_devices:=false",
                "command_timeout:=5.0")
    with spinning_node("sim_probe") as (node, spin):
        L = Listener(node)
        wait_for(lambda: len(L.gt) > 3 and len(L.js) > 3, 60, spin, "ground truth and joint_states")
        assert set(L.js[-1].name) == {"left_track_joint", "right_track_joint", "front_joint", "elongation_joint"}
        assert L.clock and L.clock[-1] > 0
        assert L.gt[-1].header.frame_id == "odom" and not L.gt[-1].tipped_over
        # Garbage first: unknown motor, NaN, bad mode -> rejected / ignored, counted on /diagnostics,
        # the node goes on. Re-sent until the counters say so: a message published right after our
        # writer matched may be lost (the sim's reader may not have matched us yet, and the
        # KEEP_LAST 10 history is overwritten by the drive commands that follow).
        from b2p2_msgs.msg import MotorCommand

        wait_for(lambda: L.diag and L.diag_values()["rejected_commands"] == "0", 30, spin,
                 "a clean /diagnostics status from the simulator", context=lambda: str(L.diag_values()))
        d0 = L.diag_values()
        assert d0["world"] == "flat" and d0["tipped_over"] == "False" and int(d0["physics_steps"]) > 0
        assert d0["nan_setpoints_ignored"] == "0"

        def garbage_counted() -> bool:
            L.command(bogus_joint=(MotorCommand.MODE_VELOCITY, 1.0))
            L.command(left_track_joint=(MotorCommand.MODE_VELOCITY, math.nan))
            L.command(left_track_joint=(17, 0.3))
            d = L.diag_values()
            return int(d["rejected_commands"]) >= 2 and int(d["nan_setpoints_ignored"]) >= 1

        wait_for(garbage_counted, 30, spin, "garbage counted on /diagnostics", context=lambda: str(L.diag_values()))
        first_bad = next(s for s in L.diag if dict((kv.key, kv.value) for kv in s.values)["rejected_commands"] != "0")
        from diagnostic_msgs.msg import DiagnosticStatus

        assert first_bad.level == DiagnosticStatus.WARN and "rejected" in first_bad.message
        assert L.diag_values()["last_rejection"] != ""
        L.drive(0.3)
        samples: list = []

        def moving() -> bool:
            L.drive(0.3)  # keep the command fresh (command_timeout 5 s of sim time)
            samples.append(L.gt[-1])
            return _t(L.gt[-1].header.stamp) > _t(samples[0].header.stamp) + 3.0

        wait_for(moving, 60, spin, "3 s of simulated driving")
        a = next(g for g in L.gt if _t(g.header.stamp) >= _t(samples[0].header.stamp) + 1.0)
        b = L.gt[-1]
        speed = (b.pose.position.x - a.pose.position.x) / (_t(b.header.stamp) - _t(a.header.stamp))
        assert speed == pytest.approx(0.3, rel=0.05)
        # the track joint's reported velocity, averaged over the same window (one sample jitters
        # with the contacts), and its position's rate agree with the ground's speed over R
        window = [j for j in L.js if _t(a.header.stamp) <= _t(j.header.stamp) <= _t(b.header.stamp)]
        i = list(window[-1].name).index("left_track_joint")
        assert len(window) > 10
        mean_velocity = sum(j.velocity[i] for j in window) / len(window)
        rate = (window[-1].position[i] - window[0].position[i]) / (_t(window[-1].header.stamp) - _t(window[0].header.stamp))
        assert mean_velocity == pytest.approx(0.3 / R, rel=0.05) and rate == pytest.approx(0.3 / R, rel=0.05)
        # Clock is monotonic; a use_sim_time node's clock follows it.
        assert all(b2 >= a2 for a2, b2 in zip(L.clock, L.clock[1:]))
        from rclpy.parameter import Parameter

        node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])
        wait_for(lambda: node.get_clock().now().nanoseconds > 0, 10, spin, "sim time on the probe's clock")
        now = node.get_clock().now().nanoseconds * 1e-9
        assert now < time.time() - 1e6  # simulated, not the epoch
        # exactly a /clock value (the probe's own /clock subscription may still be behind the time source's)
        wait_for(lambda: any(abs(c - now) < 1e-6 for c in L.clock[-200:]), 10, spin, f"/clock {now:.4f} s received")
        # Commands stop: the tracks stop after command_timeout.
        t_stop = _t(L.gt[-1].header.stamp)
        wait_for(lambda: _t(L.gt[-1].header.stamp) > t_stop + 6.5, 30, spin, "6.5 s without commands")
        assert abs(L.gt[-1].twist.linear.x) < 0.02
        # sim/reset: back at the start pose (x = 0), the clock going on.
        from std_srvs.srv import Trigger

        cli = node.create_client(Trigger, "sim/reset")
        wait_for(cli.service_is_ready, 20, spin, "sim/reset")
        assert L.gt[-1].pose.position.x > 0.5
        t_reset = L.clock[-1]
        fut = cli.call_async(Trigger.Request())
        wait_for(fut.done, 20, spin, "reset reply")
        assert fut.result().success
        # a ground truth of after the reset (its messages may arrive behind /clock's)
        wait_for(lambda: _t(L.gt[-1].header.stamp) > t_reset + 0.5, 20, spin, "ground truth after the reset")
        assert abs(L.gt[-1].pose.position.x) < 0.02 and not L.gt[-1].tipped_over
        # Valid commands only since the garbage: the counters stand still, no longer WARN for them
        # (the level may still be WARN for "behind real time" on a loaded machine).
        n_diag = len(L.diag)
        wait_for(lambda: len(L.diag) > n_diag, 10, spin, "a /diagnostics status after the reset")
        d = L.diag_values()
        bad = L.diag_values(n_diag - 1)
        assert (d["rejected_commands"], d["nan_setpoints_ignored"]) == (bad["rejected_commands"],
                                                                          bad["nan_setpoints_ignored"])
        assert L.diag[-1].level in (DiagnosticStatus.OK, DiagnosticStatus.WARN), L.diag[-1].message
        assert "rejected" not in L.diag[-1].message, L.diag[-1].message
        assert int(d["actuator_commands"]) > int(bad["rejected_commands"]) and d["tipped_over"] == "False"
        assert float(d["real_time_factor_achieved"]) > 0.0
    assert proc.alive(), proc.output()


def test_tension_events_and_rerail_service(processes, tmp_path) -> None:
    from std_srvs.srv import Trigger

    from b2p2_msgs.msg import MotorCommand, TensionEvent

    proc = _sim(processes, tmp_path, "world:=flat", "direct_io:=true", "real_time_factor:=4.0",
                "serial_devices:=false", "command_timeout:=0.0")
    with spinning_node("sim_probe") as (node, spin):
        L = Listener(node)
        cli = node.create_client(Trigger, "sim/rerail")
        wait_for(lambda: len(L.gt) > 2 and cli.service_is_ready(), 60, spin, "sim up")
        # θ = 0, l = 0: slack -> derail. Re-sent until it happens: our publisher was created just now
        # and a message published before it has matched the sim's subscription is lost.
        wait_for(lambda: (L.command(elongation_joint=(MotorCommand.MODE_POSITION, 0.0)),
                          any(e.kind == TensionEvent.DERAILED for e in L.ev))[1], 60, spin, "DERAILED event")
        ev = next(e for e in L.ev if e.kind == TensionEvent.DERAILED)
        assert ev.perimeter < ev.perimeter_min and ev.theta == pytest.approx(0.0, abs=0.05)

        def call() -> Trigger.Response:
            fut = cli.call_async(Trigger.Request())
            wait_for(fut.done, 20, spin, "rerail reply")
            return fut.result()

        assert not call().success  # still slack
        wait_for(lambda: (L.command(elongation_joint=(MotorCommand.MODE_POSITION, 0.10)),
                          any(e.kind == TensionEvent.RECOVERED for e in L.ev))[1], 60, spin, "RECOVERED event")
        assert call().success
    assert proc.alive(), proc.output()


def test_unchanged_drivers_run_against_the_simulator(processes, tmp_path) -> None:
    run = tmp_path / "run"
    sim = _sim(processes, tmp_path, "world:=flat", "real_time_factor:=1.0")
    deadline = time.monotonic() + 60
    while not (run / "devices.yaml").exists():  # the sim creates its ptys at start-up
        assert sim.alive(), sim.output()
        assert time.monotonic() < deadline, "simulator did not create its devices"
        time.sleep(0.05)
    ports = "[" + ",".join(str(run / f"motor_{j}") for j in
                           ("left_track_joint", "right_track_joint", "front_joint", "elongation_joint")) + "]"
    motor = processes.start(python_node("b2p2_control.nodes.motor_driver", "--ros-args", "-p", f"ports:={ports}"),
                            name="motor_driver")
    sensor = processes.start(python_node("b2p2_control.nodes.sensor_board_driver", "--ros-args",
                                         "-p", f"port:={run / 'sensor_board'}"), name="sensor_board_driver")
    with spinning_node("sim_probe") as (node, spin):
        L = Listener(node)
        wall0 = time.monotonic()
        wait_for(lambda: len(L.imu) > 5 and len(L.js) > 5 and len(L.gt) > 2, 90, spin,
                 "imu/chassis from sensor_board_driver and joint_states from motor_driver")
        q = L.imu[-1].orientation
        assert abs(q.x) < 0.02 and abs(q.y) < 0.02  # level on flat ground
        x0 = L.gt[-1].pose.position.x

        def driving() -> bool:
            L.drive(0.25)
            js = L.js[-1]
            if "left_track_joint" not in js.name:
                return False
            i = list(js.name).index("left_track_joint")
            return abs(js.velocity[i] - 0.25 / R) < 0.1 * 0.25 / R and L.gt[-1].pose.position.x > x0 + 0.3

        def state() -> str:
            js = L.js[-1]
            tail = motor.output().strip().splitlines()[-3:]
            return (f"{len(L.js)} joint_states, last {dict(zip(js.name, js.velocity))} rad/s; ground truth x "
                    f"{L.gt[-1].pose.position.x:.3f} m (start {x0:.3f}), {len(L.gt)} samples, sim clock "
                    f"{L.clock[-1] if L.clock else None}; motor_driver: {tail}; sim: {sim.output().strip().splitlines()[-2:]}")

        wait_for(driving, 60, spin, "the robot driven through motor_driver -> pty -> simulator", context=state)
        # real_time_factor 1: simulated time never runs ahead of the wall clock.
        assert L.clock[-1] <= (time.monotonic() - wall0) * 1.1 + 3.0
    for p in (sim, motor, sensor):
        assert p.alive(), p.output()


def test_bad_world_is_a_clear_error(processes, tmp_path) -> None:
    proc = _sim(processes, tmp_path, "world:=no_such_world")
    deadline = time.monotonic() + 60
    while proc.alive():
        assert time.monotonic() < deadline, "the simulator should exit on an unknown world"
        time.sleep(0.05)  # polling a process exit, not a synchronisation delay
    assert proc.proc.returncode == 2
    assert "unknown world 'no_such_world'" in proc.output()
