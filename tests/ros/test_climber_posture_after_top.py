"""At the top, the stair climber reconfigures the robot through the planner, over DDS:
stair_climber (DONE on its own evidence, from synthetic sensors) -> plan_path (planner) ->
front_part/command in relaxed mode -> tension_servo -> joint_plant. The front part reaches
the climber's ``posture_after_top`` along the planned path, the track's perimeter stays in
the band the whole time, and the climber's own posture commands are not an override."""

from __future__ import annotations

import math
import time

import pytest
from front_part_graph import CONFIG, assert_perimeter_in_band, start_front_part_graph
from ros_harness import installed_executable, spinning_node, wait_for

pytest.importorskip("rclpy")


def _inclination(phi: float):
    from geometry_msgs.msg import Quaternion

    # nose-up inclination phi = -(REP 103 pitch): rotation of -phi about +y
    return Quaternion(x=0.0, y=math.sin(-phi / 2), z=0.0, w=math.cos(-phi / 2))


def test_the_climber_moves_the_front_part_to_its_posture_after_the_top_through_the_planner(processes, tmp_path):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState, Range

    from b2p2_core.climbing.controller import DONE
    from b2p2_core.postures import load_postures
    from b2p2_core.robot import load_robot
    from b2p2_msgs.msg import ClimberState, FrontPartCommand, TensionState
    from b2p2_msgs.srv import EngageClimber, PlanPath

    robot = load_robot()
    stowed = load_postures()["stowed"]
    exe = installed_executable
    start_front_part_graph(processes, tmp_path / "cache")
    # the climber reads the plant's front-part joints and the test's track joints, merged by the
    # test on its own joint_states topic (one message with both, as the motor driver publishes)
    climber = processes.start([exe("b2p2_control", "stair_climber"), "--ros-args", "--params-file",
                               str(CONFIG / "stair_climber.yaml"), "-p", "top_timeout:=4.0",
                               "-p", "posture_after_top:=stowed", "-r", "joint_states:=climber/joint_states"],
                              name="stair_climber")
    feed = {"pitch": 0.0, "distance": math.inf, "track": 0.0, "track_rate": 0.0}
    plant: dict[str, float] = {}
    with spinning_node("climber_posture_test") as (node, spin):
        got: dict[str, list] = {"servo": [], "command": [], "climber": []}
        for kind, topic, key in ((TensionState, "front_part/state", "servo"),
                                 (FrontPartCommand, "front_part/command", "command"),
                                 (ClimberState, "stair_climber/state", "climber")):
            node.create_subscription(kind, topic, got[key].append, 100)
        states, commands, climber_states = got["servo"], got["command"], got["climber"]
        node.create_subscription(JointState, "joint_states",
                                 lambda m: plant.update(zip(m.name, m.position)), qos_profile_sensor_data)
        pubs = {"range": node.create_publisher(Range, "ir/distance", qos_profile_sensor_data),
                "chassis": node.create_publisher(Imu, "imu/chassis", qos_profile_sensor_data),
                "front": node.create_publisher(Imu, "imu/front", qos_profile_sensor_data),
                "joints": node.create_publisher(JointState, "climber/joint_states", qos_profile_sensor_data)}

        def publish() -> None:
            r = Range()
            r.range, r.min_range, r.max_range = float(feed["distance"]), 0.03, 0.8
            pubs["range"].publish(r)
            for key in ("chassis", "front"):
                m = Imu()
                m.orientation = _inclination(feed["pitch"])
                pubs[key].publish(m)
            if "front_joint" in plant and "elongation_joint" in plant:
                # the belts move with the time that passed, however late the timer fires (a loaded machine)
                now = time.monotonic()
                feed["track"] += feed["track_rate"] * (now - feed.setdefault("t", now))
                feed["t"] = now
                j = JointState()
                j.name = ["front_joint", "elongation_joint", robot.left_track_joint, robot.right_track_joint]
                j.position = [plant["front_joint"], plant["elongation_joint"], feed["track"], feed["track"]]
                pubs["joints"].publish(j)

        node.create_timer(0.02, publish)
        engage = node.create_client(EngageClimber, "stair_climber/engage")
        plan = node.create_client(PlanPath, "plan_path")
        wait_for(lambda: engage.service_is_ready() and plan.service_is_ready(), 60.0, spin, "climber and planner")
        wait_for(lambda: len(states) > 5 and math.isfinite(states[-1].perimeter), 30.0, spin, "servo and plant up")

        def call(on: bool):
            fut = engage.call_async(EngageClimber.Request(engage=on, source="test"))
            wait_for(fut.done, 10.0, spin, "engage reply")
            return fut.result()

        wait_for(lambda: call(True).success, 20.0, spin, "the climber engaged")
        # climbed: pitched 30 deg with the tracks turning at 0.2 m/s and nothing ahead, then level
        feed.update(pitch=math.radians(30.0), track_rate=0.2 / robot.pulley_radius)
        t_end = time.monotonic() + 1.5
        wait_for(lambda: time.monotonic() > t_end, 3.0, spin, "1.5 s of climbing")
        feed["pitch"] = 0.0
        wait_for(lambda: climber_states and climber_states[-1].state == DONE, 15.0, spin, "DONE at the top",
                 context=lambda: climber_states[-1].reason if climber_states else "no state")
        feed["track_rate"] = 0.0
        at_top = states[-1].theta_measured

        def near() -> bool:
            s = states[-1]
            return abs(s.theta_measured - stowed.theta) < 0.02 and abs(s.elongation_measured - stowed.elongation) < 0.002

        wait_for(near, 60.0, spin, "the stowed posture after the top",
                 context=lambda: f"theta {states[-1].theta_measured:.3f} l {states[-1].elongation_measured:.4f}")
        wait_for(lambda: "posture stowed: reached" in climber.output(), 10.0, spin, "the climber says it is reached")
        moving = [c for c in commands if c.source == "stair_climber posture:stowed"]
        assert len(moving) > 10 and all(c.mode == FrontPartCommand.MODE_RELAXED for c in moving)
        assert abs(at_top - stowed.theta) > 0.3, at_top  # a real reconfiguration, not already there
        # the climber's own posture commands did not count as an operator override
        assert "override" not in climber.output()
        assert_perimeter_in_band(states)
    assert "Traceback" not in climber.output()
