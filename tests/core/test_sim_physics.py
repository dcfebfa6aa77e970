"""Sanity gates of the pybullet simulator (no ROS): flat-ground tracking, curb, real stair.

The scripted command sequence is b2p2_core.sim.scripts (tension-aware: l = f(θ)). The
default physics (b2p2_sim/config/physics.yaml) uses the "calibrated" mass model; the
thesis's own masses are checked too: they tip over at the first 0.20 m riser (the
documented reason for the calibration, b2p2_sim/doc/simulator.md).
"""

from __future__ import annotations

import math

import pytest

pytest.importorskip("pybullet")

from b2p2_core.sim.engine import Simulation  # noqa: E402
from b2p2_core.sim.params import load_sim_params  # noqa: E402
from b2p2_core.sim.scripts import run_climb, run_descent  # noqa: E402
from b2p2_core.sim.world import load_world, stair_world_mapping, world_from_mapping  # noqa: E402
from b2p2_core.stairs import parse_stair_spec  # noqa: E402

SPEED_TOLERANCE = 0.05      # relative, straight line
TURN_TOLERANCE = 0.25       # relative, skid-steering turn rate


def _drive(sim: Simulation, v: float, w: float, settle: float = 1.0, measure: float = 2.0) -> tuple[float, float]:
    """Command (v m/s, w rad/s) as belt speeds, return measured (forward speed, yaw rate)."""
    g2 = sim.robot.track_gauge / 2
    sim.command_tracks(v - w * g2, v + w * g2)
    sim.step(int(settle / sim.params.time_step))
    a = sim.ground_truth()
    sim.step(int(measure / sim.params.time_step))
    b = sim.ground_truth()
    dyaw = math.atan2(math.sin(b.yaw - a.yaw), math.cos(b.yaw - a.yaw))
    # forward speed: displacement projected on the mean heading
    hx, hy = math.cos(0.5 * (a.yaw + b.yaw)), math.sin(0.5 * (a.yaw + b.yaw))
    fwd = ((b.position[0] - a.position[0]) * hx + (b.position[1] - a.position[1]) * hy) / measure
    return fwd, dyaw / measure


@pytest.mark.parametrize("v,w", [(0.3, 0.0), (0.8, 0.0), (-0.3, 0.0), (0.0, 1.0), (0.2, 0.5), (0.3, -0.4)])
def test_flat_ground_speed_and_turn_rate_follow_the_command(v: float, w: float) -> None:
    with Simulation(world=load_world("flat")) as sim:
        fwd, rate = _drive(sim, v, w)
        assert not sim.ground_truth().tipped_over
    if v:
        assert abs(fwd - v) <= SPEED_TOLERANCE * abs(v), f"speed {fwd:.3f} for {v}"
    else:
        assert abs(fwd) < 0.05
    if w:
        assert abs(rate - w) <= TURN_TOLERANCE * abs(w), f"turn rate {rate:.3f} for {w}"
    else:
        assert abs(rate) < 0.02


def test_scripted_sequence_climbs_a_020_curb_without_tipping() -> None:
    with Simulation(world=load_world("curb")) as sim:
        res = run_climb(sim, speed=0.2, timeout=40.0)
    assert res["done"] and not res["tipped_over"], res
    assert res["steps_climbed"] == 1
    assert res["z"] == pytest.approx(0.20 + sim.robot.pulley_radius, abs=0.01)


@pytest.mark.parametrize("start_x", [-0.2, 0.1])
def test_scripted_sequence_climbs_the_thesis_real_stair(start_x: float) -> None:
    """10 steps, 0.20 m rise x 0.25 m run, the stair of thesis chapter 5, two start offsets."""
    world = world_from_mapping({"name": "thesis_real", "robot_start": {"x": start_x},
                                "obstacles": [{"type": "stair", "stair": "thesis_real"}]})
    with Simulation(world=world) as sim:
        res = run_climb(sim, speed=0.2, timeout=120.0)
    assert not res["tipped_over"], res
    assert res["steps_climbed"] == 10 and res["done"], res
    assert res["z"] == pytest.approx(2.0 + sim.robot.pulley_radius, abs=0.01)
    assert res["max_inclination"] < math.radians(60.0)
    assert res["tension_events"] == 0  # the script keeps the perimeter in [L_min, L_max]


@pytest.mark.parametrize("world,steps", [("thesis_training", 9), ("bumper", 0)])
def test_scripted_sequence_crosses_the_mixed_stair_and_the_bumper(world: str, steps: int) -> None:
    with Simulation(world=load_world(world)) as sim:
        res = run_climb(sim, speed=0.2, timeout=120.0)
    assert res["done"] and not res["tipped_over"], res
    assert res["steps_climbed"] == steps


def test_the_slack_belly_hugs_a_024_curb_that_the_taut_belly_cannot_climb() -> None:
    """Relaxed mode (thesis §3.1.2.1): with the climber's 1 cm of slack the belly gives under the
    nosing, up to the robot YAML's belly_hug_depth, and the script clears a 0.24 m curb; with the
    belt taut the belly stays rigid and the same script tips over backwards at it."""
    world = load_world("1x0.24x1.5")
    runs = {}
    for slack in (0.0, 0.01):
        with Simulation(world=world) as sim:
            give = [0.0]
            step = sim.step

            def recording(n: int = 1, sim: Simulation = sim, step=step, give=give):
                out = step(n)
                give[0] = max([give[0]] + [sim.client.getJointState(sim.body, j)[0] for j in sim._bellies])
                return out

            sim.step = recording  # type: ignore[method-assign]
            runs[slack] = (run_climb(sim, speed=0.2, timeout=40.0, slack=slack), give[0])
            cap = sim.robot.belly_hug_depth
    (taut, taut_give), (relaxed, relaxed_give) = runs[0.0], runs[0.01]
    assert taut["tipped_over"] and not taut["done"], taut
    assert relaxed["done"] and not relaxed["tipped_over"] and relaxed["steps_climbed"] == 1, relaxed
    assert taut_give < 0.1 * cap  # the joint limit's softness and the lead screw's lag: millimetres
    assert 0.5 * cap < relaxed_give <= cap + 2e-3


def test_thesis_masses_tip_over_at_the_first_020_riser() -> None:
    """The honest finding behind the calibrated mass model (see the doc)."""
    with Simulation(world=load_world("curb"), params=load_sim_params(mass_model="thesis")) as sim:
        res = run_climb(sim, speed=0.2, timeout=40.0)
    assert res["tipped_over"] and res["steps_climbed"] == 0, res


def test_thesis_masses_climb_low_steps() -> None:
    world = world_from_mapping({"obstacles": [{"type": "stair", "stair": "3x0.10x0.30"}]})
    with Simulation(world=world, params=load_sim_params(mass_model="thesis")) as sim:
        res = run_climb(sim, speed=0.2, timeout=60.0)
    assert res["done"] and res["steps_climbed"] == 3 and not res["tipped_over"], res


def test_inclination_and_tip_over_are_those_of_base_link_not_of_pybullets_inertial_frame() -> None:
    """pybullet's base frame is the principal axes of base_link's inertia (8 deg of pitch from
    base_link through its ixz): standing level, the ground truth must read ~0, not 8 deg."""
    with Simulation(world=load_world("flat")) as sim:
        sim.step(int(1.0 / sim.params.time_step))
        _, inertial = sim.client.getBasePositionAndOrientation(sim.body)
        assert abs(sim.client.getEulerFromQuaternion(inertial)[1]) > math.radians(3.0)  # the trap is real
        g = sim.ground_truth()
        assert abs(g.pitch) < math.radians(1.0)
        assert g.max_inclination < math.radians(1.0), math.degrees(g.max_inclination)
        assert not g.tipped_over


def _descent(spec: str, theta_deg: float) -> dict[str, float]:
    from dataclasses import replace

    world = world_from_mapping(stair_world_mapping(replace(parse_stair_spec(spec), start="top")))
    with Simulation(world=world) as sim:
        assert sim.world.robot_start[2] == pytest.approx(math.pi)  # on the top landing, facing down
        return run_descent(sim, speed=0.15, timeout=90.0, descent_theta=math.radians(theta_deg))


def test_scripted_descent_of_the_thesis_real_stair_with_the_front_part_leading() -> None:
    """From the top landing, front part 30 deg below the chassis line: all 10 steps down, no
    tip-over, the belt never over-stretched, the nose-down pitch well short of the 75 deg criterion."""
    res = _descent("thesis_real", -30.0)
    assert res["done"] and not res["tipped_over"], res
    assert res["steps_descended"] == 10, res
    assert res["tension_events"] == 0, res
    assert math.degrees(res["max_nose_down"]) < 40.0, res
    assert abs(res["y"]) < 0.15, res  # heading kept down the stair's axis


def test_the_lowered_front_part_takes_the_steepest_grid_stair_down_gently_a_raised_one_flips() -> None:
    """Run 0.15 x rise 0.25 (59 deg): led by the front part 30 deg below the chassis line, the
    robot goes down with a much smaller nose-down pitch than with the front part in line; with
    the front part raised 40 deg nothing leads it down the first riser and it pitches over."""
    led, inline, raised = _descent("6x0.25x0.15", -30.0), _descent("6x0.25x0.15", 0.0), _descent("6x0.25x0.15", 40.0)
    assert led["done"] and led["steps_descended"] == 6 and not led["tipped_over"], led
    assert math.degrees(led["max_nose_down"]) < 55.0, led
    assert math.degrees(inline["max_nose_down"]) > math.degrees(led["max_nose_down"]) + 15.0, (led, inline)
    assert raised["tipped_over"], raised
