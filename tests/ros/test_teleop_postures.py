"""Named postures through the planner, over DDS: joystick (FIFO stand-in) -> joy_driver ->
teleop -> plan_path (planner) -> front_part/command in relaxed mode -> tension_servo ->
joint_plant. The posture is reached along the planned path, the track's perimeter stays in
the band the whole time, and releasing the deadman stops a posture where it is."""

from __future__ import annotations

import os

import pytest
from drivers_fakes import FifoJoystick
from front_part_graph import CONFIG, assert_perimeter_in_band, start_front_part_graph
from ros_harness import installed_executable, spinning_node, wait_for

pytest.importorskip("rclpy")
ENABLE, FLAT, STOWED = 4, 10, 6  # teleop_xbox.yaml: LB, R3, Back


def test_a_posture_button_moves_the_front_part_along_the_planned_path_inside_the_band(processes, tmp_path):
    from geometry_msgs.msg import Twist
    from sensor_msgs.msg import Joy

    from b2p2_core.postures import load_postures
    from b2p2_msgs.msg import FrontPartCommand, TensionState
    from b2p2_msgs.srv import PlanPath

    postures = load_postures()
    fifo = tmp_path / "js0"
    os.mkfifo(fifo)
    exe = installed_executable
    start_front_part_graph(processes, tmp_path / "cache")
    processes.start([exe("b2p2_control", "joy_driver"), "--ros-args", "-p", f"dev:={fifo}",
                     "-p", "reconnect_period:=0.05"], name="joy_driver")
    # a Joy timeout of 5 s: the test is not about it, and a loaded machine can hold Joy messages
    # back longer than the shipped 0.5 s (teleop then rightly asks for the deadman to be pressed again)
    teleop = processes.start([exe("b2p2_control", "teleop"), "--ros-args", "--params-file",
                              str(CONFIG / "teleop_xbox.yaml"), "-p", "joy_timeout:=5.0"], name="teleop")
    js = FifoJoystick(fifo, n_buttons=11)
    with spinning_node("posture_test") as (node, spin):
        states: list = []
        commands: list = []
        twists: list = []
        node.create_subscription(TensionState, "front_part/state", states.append, 100)
        node.create_subscription(Twist, "cmd_vel", twists.append, 100)
        joys: list = []
        node.create_subscription(Joy, "joy", joys.append, 100)
        node.create_subscription(FrontPartCommand, "front_part/command", commands.append, 100)
        plan = node.create_client(PlanPath, "plan_path")
        wait_for(plan.service_is_ready, 60.0, spin, "plan_path")
        js.plug()
        wait_for(lambda: len(states) > 5 and node.count_publishers("cmd_vel") > 0, 30.0, spin, "servo and teleop up")

        def near(name: str, tol: float = 0.02) -> bool:
            s, p = states[-1], postures[name]
            return abs(s.theta_measured - p.theta) < tol and abs(s.elongation_measured - p.elongation) < 0.005

        def deadman() -> None:
            """LB pressed afresh until teleop commands: the latched joy/connected false of joy_driver's
            start can reach teleop after the first Joy messages (two topics, no order) and disarm it."""
            for _ in range(5):
                js.button(ENABLE, False)
                wait_for(lambda: joys and not joys[-1].buttons[ENABLE], 5.0, spin, "a Joy with LB released")
                n = len(twists)
                js.button(ENABLE, True)
                try:
                    wait_for(lambda: len(twists) > n + 2, 3.0, spin, "teleop commanding")
                    return
                except AssertionError:
                    continue
            raise AssertionError(f"teleop never commanded with the deadman held: {teleop.output()[-1500:]}")

        # stowed (θ 1.2 rad), LB held: asked again while the planner still paves b2p2 in the background
        deadman()
        js.button(STOWED, True)
        wait_for(lambda: near("stowed"), 60.0, spin, "the stowed posture",
                 context=lambda: f"last state θ {states[-1].theta_measured:.3f} l {states[-1].elongation_measured:.4f}; "
                                 f"teleop: {teleop.output()[-1500:]}")
        js.button(STOWED, False)
        moving = [c for c in commands if c.source == "posture:stowed"]
        assert len(moving) > 20 and all(c.mode == FrontPartCommand.MODE_RELAXED for c in moving)
        thetas = [c.theta for c in moving]
        assert all(b >= a - 1e-9 for a, b in zip(thetas, thetas[1:])), "the set-points go straight to the goal"
        wait_for(lambda: "posture stowed: reached" in teleop.output(), 10.0, spin, "teleop says it is reached")

        # flat, then LB released half way: the front part stops where it is
        js.button(FLAT, True)
        wait_for(lambda: states[-1].theta_measured < 0.8, 30.0, spin, "on the way to flat")
        js.button(ENABLE, False)
        js.button(FLAT, False)
        wait_for(lambda: "posture flat: cancelled: enable released" in teleop.output(), 10.0, spin, "flat cancelled")
        n = len(states)
        wait_for(lambda: len(states) > n + 20, 10.0, spin, "states after the release")
        settled = states[-1].theta_measured
        wait_for(lambda: len(states) > n + 40, 10.0, spin, "more states")
        assert abs(states[-1].theta_measured - settled) < 0.01 and settled > 0.1, (settled, states[-1].theta_measured)

        # the track's perimeter stayed in the band all along, and the servo saw no violation
        assert_perimeter_in_band(states)
    assert "Traceback" not in teleop.output()
