"""The real stair_climber node over DDS, fed synthetic sensor topics.

Engage refused without sensors (the track odometry too), engage, relaxed-mode theta
commands at a fixed rate equal to the network's output, cmd_vel while engaged, and the
safety disengagements: stale ir/distance, inclination beyond the tip-over margin, operator
override; disengage by service. The track joints of joint_states become the odometry on
/diagnostics, and the top is declared on that evidence only: a robot level with the riser
too close (-inf) after pitching up fails safe, one that climbed and drives level with
nothing ahead is DONE.
"""

from __future__ import annotations

import math
import subprocess
import time

import numpy as np
import pytest
from ros_harness import ROOT, spinning_node, wait_for

pytest.importorskip("rclpy")


from ros_harness import installed_executable as executable  # noqa: E402


def test_help_exits_quickly():
    for exe in ("stair_climber", "train_climber", "evaluate_climber"):
        t0 = time.monotonic()
        out = subprocess.run([executable("b2p2_control", exe), "--help"], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and "usage" in out.stdout, out.stderr
        assert time.monotonic() - t0 < 20.0


def _engage(cli, spin, engage: bool, direction: int):
    """stair_climber/engage asked by the test: its reply."""
    from b2p2_msgs.srv import EngageClimber

    fut = cli.call_async(EngageClimber.Request(engage=engage, source="test", direction=direction))
    wait_for(fut.done, 10, spin, "engage reply")
    return fut.result()


def _publish_still(pubs, robot, distance: float, inclination: float) -> None:
    """One sample of a robot standing still: range (m), both inclinometers at ``inclination``
    (rad, nose-up > 0, so the front part in line), the joints and the track odometry at rest."""
    from sensor_msgs.msg import Imu, JointState, Range

    r = Range(); r.range = distance; r.min_range = 0.03; r.max_range = 0.8
    pubs["range"].publish(r)
    for k in ("chassis", "front"):
        m = Imu(); m.orientation = _quat_for_inclination(inclination); pubs[k].publish(m)
    j = JointState()
    j.name = ["front_joint", "elongation_joint", robot.left_track_joint, robot.right_track_joint]
    j.position = [0.0, 0.095, 0.0, 0.0]
    pubs["joints"].publish(j)


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _quat_for_inclination(phi: float):
    from geometry_msgs.msg import Quaternion

    # nose-up inclination phi = -(REP 103 pitch): rotation of -phi about +y
    return Quaternion(x=0.0, y=math.sin(-phi / 2), z=0.0, w=math.cos(-phi / 2))


def test_stair_climber_over_dds(processes):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState, Range
    from std_srvs.srv import Trigger

    from b2p2_core.climbing.artifact import default_weights_path, load_weights
    from b2p2_core.climbing.controller import DONE, FAULT, ClimberConfig, ClimberCore
    from b2p2_core.robot import load_robot
    from b2p2_msgs.msg import ClimberState, FrontPartCommand
    from b2p2_msgs.srv import EngageClimber

    robot = load_robot()
    cfg = ROOT / "b2p2_control" / "config" / "stair_climber.yaml"
    # top_timeout shortened from the YAML's 10 s (still above done_distance / forward_speed = 2.5 s,
    # and descent_done_distance / descent_speed = 3.3 s): the fail-safe at a false top comes sooner
    proc = processes.start([executable("b2p2_control", "stair_climber"), "--ros-args", "--params-file", str(cfg),
                            "-p", "top_timeout:=4.0", "-p", "descent_done_distance:=0.5",
                            "-p", "descent_policy:=hand"], name="stair_climber")
    feed = {"distance": 0.25, "gamma": 0.0, "chassis": 0.0, "theta": 0.0, "l": 0.095, "range_on": True,
            "tracks_on": False, "track": 0.0, "track_rate": 0.0}  # track: rad of the drive pulleys
    got = {"cmd": [], "vel": [], "state": [], "diag": []}
    with spinning_node("climber_test") as (node, spin):
        pubs = {
            "range": node.create_publisher(Range, "ir/distance", qos_profile_sensor_data),
            "chassis": node.create_publisher(Imu, "imu/chassis", qos_profile_sensor_data),
            "front": node.create_publisher(Imu, "imu/front", qos_profile_sensor_data),
            "joints": node.create_publisher(JointState, "joint_states", qos_profile_sensor_data),
            "cmd": node.create_publisher(FrontPartCommand, "front_part/command", 10),
        }
        node.create_subscription(FrontPartCommand, "front_part/command",
                                 lambda m: got["cmd"].append(m) if m.source == "stair_climber" else None, 10)
        node.create_subscription(Twist, "cmd_vel", lambda m: got["vel"].append(m), 10)
        node.create_subscription(ClimberState, "stair_climber/state", lambda m: got["state"].append(m), 10)
        node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: got["diag"].extend(
            {kv.key: kv.value for kv in st.values} for st in m.status if st.name == "stair_climber: climb"), 10)
        cli = node.create_client(EngageClimber, "stair_climber/engage")
        turner = node.create_client(Trigger, "stair_climber/turn_around")

        def publish():
            if feed["range_on"]:
                r = Range(); r.range = float(feed["distance"]); r.min_range = 0.03; r.max_range = 0.8
                pubs["range"].publish(r)
            for key, pub in (("chassis", pubs["chassis"]), ("gamma", pubs["front"])):
                m = Imu(); m.orientation = _quat_for_inclination(feed[key]); pub.publish(m)
            names, pos = ["front_joint", "elongation_joint"], [feed["theta"], feed["l"]]
            if feed["tracks_on"]:
                # the belts move with the time that passed, however late the timer fires (a loaded machine)
                now = time.monotonic()
                feed["track"] += feed["track_rate"] * (now - feed.setdefault("t", now))
                feed["t"] = now
                names += [robot.left_track_joint, robot.right_track_joint]
                pos += [feed["track"], feed["track"]]
            j = JointState(); j.name = names; j.position = pos
            pubs["joints"].publish(j)

        node.create_timer(0.02, publish)
        wait_for(lambda: cli.service_is_ready() and proc.alive(), 30, spin, "stair_climber/engage")

        def call(engage: bool, direction: int = 0):  # 0: EngageClimber.Request.DIRECTION_UP
            return _engage(cli, spin, engage, direction)

        def last_state():
            return got["state"][-1] if got["state"] else None

        # 1. engage: the inputs flow (refused until the track odometry does), commands come at the fixed rate
        wait_for(lambda: last_state() is not None and math.isfinite(last_state().distance_input)
                 and math.isfinite(last_state().inclination_input), 15, spin, "the climber sees the sensors")
        res = call(True)
        assert not res.success and "stale joint_states track odometry" in res.message, res.message
        feed["tracks_on"] = True
        wait_for(lambda: call(True).success, 10, spin, "engage with the track odometry")
        got["cmd"].clear()
        wait_for(lambda: len(got["cmd"]) >= 10, 10, spin, "10 theta commands")
        c = got["cmd"][-1]
        assert c.mode == FrontPartCommand.MODE_RELAXED and c.command_type == FrontPartCommand.COMMAND_POSITION
        # the same network offline, same inputs -> the same theta command
        w, spec, _ = load_weights(default_weights_path())
        core = ClimberCore(w, spec, ClimberConfig())
        core.on_distance(feed["distance"], 0.0); core.on_front(feed["gamma"], 0.0)
        core.on_chassis(0.0, 0.0); core.on_joints(feed["theta"], feed["l"], 0.0); core.on_tracks(0.0, 0.0, 0.0)
        core.request(True, "t", 0.0)
        expect = core.step(0.0)
        assert c.theta == pytest.approx(expect.theta, abs=1e-9)
        assert c.elongation == pytest.approx(expect.elongation, abs=1e-9)
        stamps = [_stamp(m) for m in got["cmd"][-10:]]
        period = float(np.median(np.diff(stamps)))
        assert period == pytest.approx(0.05, abs=0.02)  # 20 Hz
        wait_for(lambda: got["vel"] and got["vel"][-1].linear.x == pytest.approx(0.20), 5, spin, "cmd_vel 0.2 m/s")
        assert last_state().engaged

        # 2. stale ir/distance -> FAULT and a zero cmd_vel
        feed["range_on"] = False
        wait_for(lambda: last_state().state == FAULT and "stale ir/distance" in last_state().reason, 10, spin,
                 "disengage on stale ir/distance")
        wait_for(lambda: got["vel"][-1].linear.x == 0.0, 5, spin, "a zero cmd_vel")
        fault = next(m for m in got["state"] if m.state == FAULT)
        t_end = time.monotonic() + 0.5
        wait_for(lambda: time.monotonic() > t_end, 2, spin, "a quiet half second")
        # (topics are not ordered with each other: a command of the tick before the fault may
        # arrive after the fault's state, so compare the stamps)
        late = [m for m in got["cmd"] if _stamp(m) >= _stamp(fault)]
        assert not late, "commands published after the disengagement"
        assert not call(True).success  # still stale: refused
        feed["range_on"] = True

        # 3. inclination beyond the tip-over margin (65 deg)
        wait_for(lambda: call(True).success, 10, spin, "re-engage")
        feed["gamma"] = math.radians(70.0)
        wait_for(lambda: last_state().state == FAULT and "tip-over margin" in last_state().reason, 10, spin,
                 "disengage on inclination")
        feed["gamma"] = 0.0

        # 4. operator override: a front-part command from teleop
        wait_for(lambda: call(True).success, 10, spin, "re-engage")
        o = FrontPartCommand(); o.source = "teleop"; o.theta = math.nan; o.elongation = math.nan
        pubs["cmd"].publish(o)
        wait_for(lambda: last_state().state == FAULT and "override" in last_state().reason, 10, spin,
                 "disengage on override")

        # 5. engage then disengage by service
        assert call(True).success
        r = call(False)
        assert r.success and r.state == 0
        wait_for(lambda: not last_state().engaged and last_state().state == 0, 5, spin, "disengaged state")

        # 6. the track joints are the odometry: 3 rad of the drive pulleys since engagement
        # (m = rad x the robot YAML's pulley radius), on /diagnostics
        assert call(True).success
        got["diag"].clear()
        wait_for(lambda: got["diag"] and got["diag"][-1]["engaged"] == "True", 5, spin, "diagnostics while engaged")
        assert got["diag"][-1]["odometry_m"] == "0.000"
        feed["track"] += 3.0
        wait_for(lambda: got["diag"][-1]["odometry_m"] == f"{3.0 * robot.pulley_radius:.3f}", 5, spin,
                 "the odometry on /diagnostics", context=lambda: str(got["diag"][-1]))

        def climb(pitch_deg: float, ahead: float, seconds: float) -> None:
            """Pitched at pitch_deg with the tracks turning at 0.2 m/s, range ``ahead``, for ``seconds``."""
            feed.update(gamma=math.radians(pitch_deg), chassis=math.radians(pitch_deg), distance=ahead,
                        track_rate=0.2 / robot.pulley_radius)
            t_end = time.monotonic() + seconds
            wait_for(lambda: time.monotonic() > t_end, seconds + 1, spin, f"{seconds} s pitched at {pitch_deg} deg")
            assert last_state().engaged, last_state().reason

        # 7. a false top: pitched up at the riser (the next riser in range), then level at its foot
        # with the riser too close (-inf) and the tracks spinning: never DONE, a fault after top_timeout
        got["state"].clear()
        climb(30.0, 0.3, 1.5)
        feed.update(gamma=0.0, chassis=0.0, distance=-math.inf)
        wait_for(lambda: last_state().state == FAULT, 10, spin, "the fail-safe at a false top",
                 context=lambda: last_state().reason)
        assert last_state().reason.startswith("top not confirmed") and "too close" in last_state().reason
        assert all(m.state != DONE for m in got["state"])
        seen = [m for m in got["state"] if m.engaged][-1].distance_input  # the network's input at -inf
        assert math.isfinite(seen) and seen < 0.8

        # 8. the top: pitched with nothing ahead (the last step seen from the stair), then level
        # with nothing ahead over done_distance (0.5 m at 0.2 m/s)
        assert call(True).success
        climb(30.0, math.inf, 1.5)
        feed.update(gamma=0.0, chassis=0.0)
        t_level = time.monotonic()
        wait_for(lambda: last_state().state == DONE, 10, spin, "DONE at the top", context=lambda: last_state().reason)
        assert time.monotonic() - t_level >= 0.5 / 0.2 - 0.3
        assert last_state().reason.startswith("done: at the top") and not last_state().engaged
        wait_for(lambda: got["vel"][-1].linear.x == 0.0, 5, spin, "a zero cmd_vel at the top")

        # 9. engaged to descend: an unknown direction is refused; going down, the front part is
        # held 30 deg below the chassis line (descent_policy hand) at descent_speed (0.15 m/s) and
        # the state says so
        r = call(True, direction=7)
        assert not r.success and "unknown direction 7" in r.message, r.message
        feed.update(distance=math.inf)
        assert call(True, direction=EngageClimber.Request.DIRECTION_DOWN).success
        got["cmd"].clear()
        wait_for(lambda: len(got["cmd"]) >= 3 and got["vel"][-1].linear.x == pytest.approx(0.15), 10, spin,
                 "descent commands")
        assert got["cmd"][-1].theta == pytest.approx(math.radians(-30.0), abs=1e-9)
        wait_for(lambda: last_state().descending and last_state().engaged, 5, spin, "descending in the state")
        assert "to descend" in last_state().reason

        # 10. turning around in place: refused while engaged; disengaged, cmd_vel turns the robot
        # (angular.z only) and the state says TURNING; a tilt beyond 12 deg stops it (FAULT, zero cmd_vel)
        def turn_around():
            fut = turner.call_async(Trigger.Request())
            wait_for(fut.done, 10, spin, "turn_around reply")
            return fut.result()

        r = turn_around()
        assert not r.success and "the climber is engaged" in r.message, r.message
        assert call(False).success
        feed.update(track_rate=0.0, chassis=0.0, gamma=0.0)
        r = turn_around()
        assert r.success and "turning 180 deg" in r.message, r.message
        wait_for(lambda: last_state().state == ClimberState.STATE_TURNING and got["vel"][-1].angular.z > 0.2, 10,
                 spin, "turning", context=lambda: last_state().reason)
        assert got["vel"][-1].linear.x == 0.0
        feed.update(chassis=math.radians(15.0), gamma=math.radians(15.0))
        wait_for(lambda: last_state().state == FAULT and "tilting while turning" in last_state().reason, 10, spin,
                 "the turn stopped by the tilt", context=lambda: last_state().reason)
        wait_for(lambda: got["vel"][-1].angular.z == 0.0, 5, spin, "a zero cmd_vel")
        r = turn_around()
        assert not r.success and r.message.startswith("refused: tilted"), r.message
        # a disengage request stops a turn too (the teleop's disengage button, its deadman)
        feed.update(chassis=0.0, gamma=0.0)
        wait_for(lambda: turn_around().success, 10, spin, "turning again")
        wait_for(lambda: got["vel"][-1].angular.z > 0.2, 10, spin, "turning")
        r = call(False)
        assert r.success and "turn cancelled: disengaged by test" in r.message, r.message
        wait_for(lambda: got["vel"][-1].angular.z == 0.0 and last_state().state == ClimberState.STATE_DISENGAGED,
                 5, spin, "the turn stopped by the disengage", context=lambda: last_state().reason)
        assert r.stamp.sec > 0 or r.stamp.nanosec > 0  # the climber's time of the answer
        assert proc.alive()


def test_stair_climber_on_simulated_time_refuses_to_engage_before_the_first_clock(processes):
    """use_sim_time and no /clock yet: the node's time is 0, every input looks fresh then and
    stale at the first clock message, so engaging is refused until the clock runs; then it engages."""
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState, Range

    from b2p2_core.robot import load_robot
    from b2p2_msgs.msg import ClimberState
    from b2p2_msgs.srv import EngageClimber

    robot = load_robot()
    cfg = ROOT / "b2p2_control" / "config" / "stair_climber.yaml"
    proc = processes.start([executable("b2p2_control", "stair_climber"), "--ros-args", "--params-file", str(cfg),
                            "-p", "use_sim_time:=true"], name="stair_climber")
    sim = {"t": 0.0, "clock_on": False}
    states: list = []
    with spinning_node("climber_clock_test") as (node, spin):
        pubs = {k: node.create_publisher(t, n, qos_profile_sensor_data) for k, t, n in (
            ("range", Range, "ir/distance"), ("chassis", Imu, "imu/chassis"), ("front", Imu, "imu/front"),
            ("joints", JointState, "joint_states"))}
        pub_clock = node.create_publisher(Clock, "/clock", 10)
        node.create_subscription(ClimberState, "stair_climber/state", states.append, 10)
        cli = node.create_client(EngageClimber, "stair_climber/engage")

        def publish():
            if sim["clock_on"]:
                sim["t"] += 0.02
                c = Clock(); c.clock.sec = int(sim["t"]); c.clock.nanosec = int((sim["t"] % 1.0) * 1e9)
                pub_clock.publish(c)
            _publish_still(pubs, robot, 0.5, 0.0)

        node.create_timer(0.02, publish)
        wait_for(lambda: cli.service_is_ready() and proc.alive(), 30, spin, "stair_climber/engage")

        def call(engage: bool, direction: int = 0):  # 0: EngageClimber.Request.DIRECTION_UP
            return _engage(cli, spin, engage, direction)

        wait_for(lambda: node.count_subscribers("imu/front") > 0, 10, spin, "the climber subscribed")
        for _ in range(3):  # inputs flow, time does not
            res = call(True)
            assert not res.success and "no /clock" in res.message, res.message
        sim["clock_on"] = True
        wait_for(lambda: states and states[-1].header.stamp.sec + states[-1].header.stamp.nanosec > 0, 15, spin,
                 "the climber ticks on simulated time")
        wait_for(lambda: call(True).success, 10, spin, "engaged once the clock runs")
        assert call(False).success


def test_stair_climber_descends_with_the_descent_network(processes, tmp_path):
    """descent_policy network: going down, the front part follows the descent weights artifact
    (the hand posture plus its correction on the signed inclination), and the state names it."""
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState, Range

    from b2p2_core.climbing.artifact import save_weights
    from b2p2_core.climbing.network import DESCENT_NETWORK, forward
    from b2p2_core.robot import load_robot
    from b2p2_msgs.msg import ClimberState, FrontPartCommand
    from b2p2_msgs.srv import EngageClimber

    w = np.zeros(15)
    w[1], w[10] = 1.0, 0.5  # a correction on the inclination alone
    weights = save_weights(tmp_path / "descent.yaml", w, DESCENT_NETWORK, "descender_test", "t1", {"method": "test"})
    robot = load_robot()
    cfg = ROOT / "b2p2_control" / "config" / "stair_climber.yaml"
    proc = processes.start([executable("b2p2_control", "stair_climber"), "--ros-args", "--params-file", str(cfg),
                            "-p", "descent_policy:=network", "-p", f"descent_weights_file:={weights}"],
                           name="stair_climber")
    beta = -0.3  # rad, nose-down
    states: list = []
    cmds: list = []
    with spinning_node("climber_descent_test") as (node, spin):
        pubs = {k: node.create_publisher(t, n, qos_profile_sensor_data) for k, t, n in (
            ("range", Range, "ir/distance"), ("chassis", Imu, "imu/chassis"), ("front", Imu, "imu/front"),
            ("joints", JointState, "joint_states"))}
        node.create_subscription(ClimberState, "stair_climber/state", states.append, 10)
        node.create_subscription(FrontPartCommand, "front_part/command",
                                 lambda m: cmds.append(m) if m.source == "stair_climber" else None, 10)
        cli = node.create_client(EngageClimber, "stair_climber/engage")

        node.create_timer(0.02, lambda: _publish_still(pubs, robot, math.inf, beta))
        wait_for(lambda: cli.service_is_ready() and proc.alive(), 30, spin, "stair_climber/engage")
        wait_for(lambda: states, 10, spin, "a state")
        assert "descender_test t1" in states[-1].controller, states[-1].controller
        wait_for(lambda: _engage(cli, spin, True, EngageClimber.Request.DIRECTION_DOWN).success, 10, spin,
                 "engaged to descend")
        cmds.clear()
        wait_for(lambda: len(cmds) >= 3, 10, spin, "descent commands")
        expected = float(forward(w, np.array([0.8]), np.array([beta]), DESCENT_NETWORK)[0])
        assert cmds[-1].theta == pytest.approx(expected, abs=1e-6)
        assert abs(expected - math.radians(-30.0)) > 0.05  # not the hand posture
        assert _engage(cli, spin, False, 0).success and proc.alive()


def test_train_and_evaluate_a_descent_network_from_the_command_line(tmp_path):
    # train_climber --descend writes a descent artifact (its task and network in it);
    # evaluate_climber --descend runs it down a stair in the quasi-static simulator
    import yaml

    out = tmp_path / "descent.yaml"
    r = subprocess.run([executable("b2p2_control", "train_climber"), "--descend", "--method", "cmaes",
                        "--generations", "2", "--population", "6", "--validation", "0", "--no-progress",
                        "--stair", "2x0.15x0.30", "--workers", "1", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    doc = yaml.safe_load(out.read_text())
    assert doc["name"].startswith("descender_cmaes") and doc["provenance"]["task"] == "descend"
    assert doc["network"]["out_offset"] == pytest.approx(math.radians(-30.0)) and doc["network"]["beta_min"] == -math.inf
    for policy in (["--weights", str(out)], ["--policy", "hand"]):
        r = subprocess.run([executable("b2p2_control", "evaluate_climber"), "--descend", "--stair", "3x0.17x0.28",
                            *policy], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        assert "simulator: quasi-static" in r.stdout and "success 1/1" in r.stdout, r.stdout
