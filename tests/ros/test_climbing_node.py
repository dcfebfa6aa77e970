"""The real stair_climber node over DDS, fed synthetic sensor topics.

Engage refused without sensors, engage, relaxed-mode theta commands at a fixed rate equal
to the network's output, cmd_vel while engaged, and the safety disengagements: stale
ir/distance, inclination beyond the tip-over margin, operator override; disengage by
service.
"""

from __future__ import annotations

import math
import subprocess
import time
from pathlib import Path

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


def _quat_for_inclination(phi: float):
    from geometry_msgs.msg import Quaternion

    # nose-up inclination phi = -(REP 103 pitch): rotation of -phi about +y
    return Quaternion(x=0.0, y=math.sin(-phi / 2), z=0.0, w=math.cos(-phi / 2))


def test_stair_climber_over_dds(processes):
    from b2p2_msgs.msg import ClimberState, FrontPartCommand
    from b2p2_msgs.srv import EngageClimber
    from geometry_msgs.msg import Twist
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState, Range

    from b2p2_core.climbing.artifact import default_weights_path, load_weights
    from b2p2_core.climbing.controller import FAULT, ClimberConfig, ClimberCore

    cfg = ROOT / "b2p2_control" / "config" / "stair_climber.yaml"
    proc = processes.start([executable("b2p2_control", "stair_climber"), "--ros-args", "--params-file", str(cfg)],
                           name="stair_climber")
    feed = {"distance": 0.25, "gamma": 0.0, "chassis": 0.0, "theta": 0.0, "l": 0.095, "range_on": True}
    got = {"cmd": [], "vel": [], "state": []}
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
        cli = node.create_client(EngageClimber, "stair_climber/engage")

        def publish():
            if feed["range_on"]:
                r = Range(); r.range = float(feed["distance"]); r.min_range = 0.03; r.max_range = 0.8
                pubs["range"].publish(r)
            for key, pub in (("chassis", pubs["chassis"]), ("gamma", pubs["front"])):
                m = Imu(); m.orientation = _quat_for_inclination(feed[key]); pub.publish(m)
            j = JointState(); j.name = ["front_joint", "elongation_joint"]; j.position = [feed["theta"], feed["l"]]
            pubs["joints"].publish(j)

        node.create_timer(0.02, publish)
        wait_for(lambda: cli.service_is_ready() and proc.alive(), 30, spin, "stair_climber/engage")

        def call(engage: bool):
            fut = cli.call_async(EngageClimber.Request(engage=engage, source="test"))
            wait_for(fut.done, 10, spin, "engage reply")
            return fut.result()

        def last_state():
            return got["state"][-1] if got["state"] else None

        # 1. engage: the inputs flow, commands come at the fixed rate
        wait_for(lambda: last_state() is not None and math.isfinite(last_state().distance_input)
                 and math.isfinite(last_state().inclination_input), 15, spin, "the climber sees the sensors")
        res = call(True)
        assert res.success, res.message
        got["cmd"].clear()
        wait_for(lambda: len(got["cmd"]) >= 10, 10, spin, "10 theta commands")
        c = got["cmd"][-1]
        assert c.mode == FrontPartCommand.MODE_RELAXED and c.command_type == FrontPartCommand.COMMAND_POSITION
        # the same network offline, same inputs -> the same theta command
        w, spec, _ = load_weights(default_weights_path())
        core = ClimberCore(w, spec, ClimberConfig())
        core.on_distance(feed["distance"], 0.0); core.on_front(feed["gamma"], 0.0)
        core.on_chassis(0.0, 0.0); core.on_joints(feed["theta"], feed["l"], 0.0)
        core.request(True, "t", 0.0)
        expect = core.step(0.0)
        assert c.theta == pytest.approx(expect.theta, abs=1e-9)
        assert c.elongation == pytest.approx(expect.elongation, abs=1e-9)
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in got["cmd"][-10:]]
        period = float(np.median(np.diff(stamps)))
        assert period == pytest.approx(0.05, abs=0.02)  # 20 Hz
        wait_for(lambda: got["vel"] and got["vel"][-1].linear.x == pytest.approx(0.20), 5, spin, "cmd_vel 0.2 m/s")
        assert last_state().engaged

        # 2. stale ir/distance -> FAULT and a zero cmd_vel
        feed["range_on"] = False
        wait_for(lambda: last_state().state == FAULT and "stale ir/distance" in last_state().reason, 10, spin,
                 "disengage on stale ir/distance")
        wait_for(lambda: got["vel"][-1].linear.x == 0.0, 5, spin, "a zero cmd_vel")
        n_cmd = len(got["cmd"])
        t_end = time.monotonic() + 0.5
        wait_for(lambda: time.monotonic() > t_end, 2, spin, "a quiet half second")
        assert len(got["cmd"]) == n_cmd, "commands published after the disengagement"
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
        assert proc.alive()
