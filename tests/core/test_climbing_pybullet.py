"""The climber's runtime logic (the node's ClimberCore) drives the pybullet simulator."""

from __future__ import annotations

import pytest

pytest.importorskip("pybullet")

from b2p2_core.climbing.artifact import default_weights_path, load_weights  # noqa: E402
from b2p2_core.climbing.pybullet_eval import run_stair  # noqa: E402
from b2p2_core.stairs import parse_stair_spec  # noqa: E402


def test_shipped_network_climbs_low_steps_in_pybullet():
    w, spec, _ = load_weights(default_weights_path())
    out = run_stair(w, spec, parse_stair_spec("2x0.10x0.30"), timeout=40.0)
    assert out.success and not out.tipped, out
    assert out.steps_climbed == 2


def test_heading_kept_in_a_stairwell_from_a_skewed_start():
    # Started 8 deg off the stair's axis, the climber squares up from the walls and the roll
    # (its own sensors only: the ground truth only judges). Without heading keeping the
    # robot drifts towards a wall.
    import math

    from b2p2_core.climbing.heading import HeadingConfig
    from b2p2_core.robot import load_robot

    w, spec, _ = load_weights(default_weights_path())
    stair = parse_stair_spec("3x0.15x0.30")
    kept = run_stair(w, spec, stair, timeout=60.0, start_yaw=math.radians(8.0))
    off = HeadingConfig.for_robot(load_robot(), psi_gain=0.0, offset_gain=0.0, roll_gain=0.0)
    drifting = run_stair(w, spec, stair, timeout=60.0, start_yaw=math.radians(8.0), heading=off)
    assert kept.success and not kept.tipped, kept
    assert kept.max_offset < 0.15, kept
    assert drifting.max_offset > kept.max_offset + 0.05, (drifting.max_offset, kept.max_offset)


def test_lowered_front_part_props_the_chassis_as_the_flat_ground_model_says():
    # The descent reads the path's slope as the inclination less model.flat_inclination: on
    # flat ground the physics must agree with it (front part lowered 30 deg: ~15 deg nose up).
    import math

    from b2p2_core.climbing.model import PlanarRobot, flat_inclination
    from b2p2_core.sim.engine import Simulation
    from b2p2_core.sim.world import load_world

    m = PlanarRobot.from_robot()
    sim = Simulation(world=load_world("flat"))
    try:
        for deg in (0.0, -20.0, -30.0):
            theta = math.radians(deg)
            l = float(m.relaxed_elongation(theta))
            sim.command_tracks(0.0, 0.0)
            sim.command_front(theta, l)
            sim.step(int(round(3.0 / sim.params.time_step)))
            expected = float(flat_inclination(m, theta, l))
            got = sim.ground_truth().inclination
            assert abs(got - expected) < math.radians(1.0), (deg, math.degrees(got), math.degrees(expected))
        assert math.degrees(expected) > 10.0  # the -30 deg case is far from level
    finally:
        sim.close()


def test_climber_goes_down_a_stair_from_its_top_landing():
    # A stair that starts the robot at its top: the climber engaged to descend leads with the
    # lowered front part, counts its way down from its own sensors and says DONE at the bottom.
    from dataclasses import replace

    w, spec, _ = load_weights(default_weights_path())
    stair = replace(parse_stair_spec("4x0.18x0.25"), start="top")
    out = run_stair(w, spec, stair, timeout=60.0)
    assert out.success and out.done and not out.tipped, out
    assert out.steps_climbed == 4  # steps descended, from the ground truth
    assert out.max_yaw < 0.1, out  # square to the stair going down
    assert "bottom reached, climber DONE" in out.reason
