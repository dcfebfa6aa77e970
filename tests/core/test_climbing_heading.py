"""The stair climber's heading keeping: the roll it steers on, and the sign of the correction."""

from __future__ import annotations

import math
from types import SimpleNamespace

from b2p2_control.nodes.stair_climber import PARAMETERS, _roll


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


def test_the_correction_turns_against_the_skew():
    # Skewed to the left (yaw > 0) on the nosings, the right side climbs first: negative roll
    # (REP 103), so angular.z = gain * roll < 0 turns right, back towards the stair's axis.
    gain = PARAMETERS["heading_gain"][0]
    assert gain > 0
    assert gain * _roll(_q(-0.08, 0.5, 0.13)) < 0
