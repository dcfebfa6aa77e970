"""Heading keeping from the lateral range finders (thesis §5.7): estimator, law, node, physics."""

from __future__ import annotations

import math
import random
from types import SimpleNamespace

import pytest

from b2p2_control.nodes.stair_climber import _roll
from b2p2_core.climbing.heading import HeadingConfig, HeadingEstimator, HeadingKeeper, sensors_of
from b2p2_core.robot import load_robot

WALL = 0.6  # m, each wall's distance from the stairwell's axis


def _readings(y: float, psi: float, cfg: HeadingConfig, noise: float, rng: random.Random,
              left_wall: float | None = WALL, right_wall: float | None = -WALL) -> tuple[float, float]:
    """What the two lateral sensors read, base_link at lateral y with yaw psi (inf: no wall)."""
    out = []
    for s, wall in zip(cfg.sensors, (left_wall, right_wall)):
        if wall is None:
            out.append(math.inf)
            continue
        p = y + s.x * math.sin(psi) + s.y * math.cos(psi)
        out.append(s.side * (wall - p) / math.cos(psi) + rng.gauss(0.0, noise))
    return out[0], out[1]


def _drive(est: HeadingEstimator, psi: float, metres: float, y0: float = 0.0, noise: float = 0.02,
           seed: int = 1, **walls) -> float:
    """Drive straight at yaw psi (odometry: no turn) for ``metres``; returns the true y."""
    rng, y, ds = random.Random(seed), y0, 0.01
    for _ in range(int(metres / ds)):
        y += ds * math.sin(psi)
        est.predict(ds, ds, ds)
        est.update(*_readings(y, psi, est.config, noise, rng, **walls))
    return y


def test_robot_yaml_sensors_look_left_and_right_from_mid_chassis():
    left, right = sensors_of(load_robot().sensors)
    assert (left.side, right.side) == (1, -1)
    assert left.y > 0 > right.y and left.x == right.x


@pytest.mark.parametrize("psi", [0.12, -0.08])
def test_yaw_the_odometry_does_not_see_is_found_from_the_walls(psi):
    # The robot starts skewed (the filter assumes square, within 10 deg) and drives straight:
    # its drift between the walls gives the yaw away within half a metre.
    est = HeadingEstimator()
    y = _drive(est, psi, 0.6)
    assert abs(est.psi - psi) < 0.04, (est.psi, psi)
    assert abs(est.offset() - y) < 0.02
    assert est.walls == 2 and est.counters["rejected_readings"] < 5


def test_one_wall_is_enough_and_no_wall_leaves_the_odometry():
    est = HeadingEstimator()
    _drive(est, 0.1, 0.8, right_wall=None)
    assert est.walls == 1 and abs(est.psi - 0.1) < 0.05
    blind = HeadingEstimator()
    _drive(blind, 0.1, 0.8, left_wall=None, right_wall=None)
    assert blind.walls == 0 and blind.psi == 0.0  # nothing to see: dead reckoning only


def test_readings_out_of_range_are_no_wall_and_a_door_is_relearned():
    est = HeadingEstimator()
    est.update(math.nan, math.inf)
    est.update(-math.inf, 0.05)   # too close / below the valid range
    est.update(0.95, 0.85)        # beyond the sensor's range
    assert est.walls == 0
    _drive(est, 0.0, 0.3)
    # a doorway on the left: the wall is 0.3 m further for a while, then the wall goes on
    rng = random.Random(3)
    for _ in range(30):
        est.predict(0.01, 0.01, 0.01)
        left, right = _readings(est.y, 0.0, est.config, 0.005, rng, left_wall=WALL + 0.3)
        est.update(left, right)
    assert est.counters["walls_relearned"] >= 1
    assert abs(est.psi) < 0.05  # the doorway did not turn the estimate


def test_the_law_turns_back_to_the_axis_and_the_middle():
    keeper = HeadingKeeper()
    est = keeper.estimator
    _drive(est, 0.0, 0.3)
    assert abs(keeper.turn_rate()) < 0.02
    est.x[1] = 0.1                      # turned left: turn right
    assert keeper.turn_rate() < 0
    est.x[1] = 0.0
    est.x[0] = 0.1                      # left of the middle: turn right
    assert keeper.turn_rate() < 0
    est.x[0] = 0.0
    # skewed to the left on the nosings the right side climbs first: negative roll (REP 103)
    assert keeper.turn_rate(roll=-0.08) < 0
    est.x[1] = 5.0
    assert keeper.turn_rate() == -keeper.config.max_turn_rate


def test_blind_the_law_steers_on_the_roll_not_on_the_belts_difference():
    # no wall in range: a belt held by a riser turns slower than its twin; the chassis goes
    # straight, so the odometric "turn" must not be steered on; the roll still is
    keeper = HeadingKeeper()
    est = keeper.estimator
    for _ in range(30):
        est.predict(0.01, 0.006, 0.014)  # 0.12 m of belt difference: 0.39 rad by the odometry
        est.update(math.inf, math.inf)
    assert est.walls == 0 and est.psi > 0.3
    assert keeper.turn_rate() == 0.0
    assert keeper.turn_rate(roll=-0.08) < 0
    est.update(*_readings(0.0, 0.0, est.config, 0.0, random.Random(1), right_wall=None))
    assert est.walls == 1 and keeper.turn_rate() < 0  # a wall anchors the estimate: steered on


def _q(roll: float, pitch: float = 0.0, yaw: float = 0.0) -> SimpleNamespace:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return SimpleNamespace(w=cr * cp * cy + sr * sp * sy, x=sr * cp * cy - cr * sp * sy,
                           y=cr * sp * cy + sr * cp * sy, z=cr * cp * sy - sr * sp * cy)


def test_roll_of_a_pitched_rolled_quaternion_and_bad_input():
    assert math.isclose(_roll(_q(0.1, 0.6, 0.3)), 0.1, abs_tol=1e-12)
    assert math.isclose(_roll(_q(-0.25, -0.4)), -0.25, abs_tol=1e-12)
    assert math.isnan(_roll(SimpleNamespace(w=0.0, x=0.0, y=0.0, z=0.0)))
    assert math.isnan(_roll(SimpleNamespace(w=math.nan, x=0.0, y=0.0, z=0.0)))
