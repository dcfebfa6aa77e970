"""Turning around in place (b2p2_core.climbing.turn): the yaw from the track odometry, the
ramp-down to the end, and the stops (tilt, stale odometry, timeout)."""

from __future__ import annotations

import math

import pytest

from b2p2_core.climbing.turn import TurnAround, TurnConfig

GAUGE = 0.31  # m, the robot YAML's track gauge
DT = 0.05     # s, the stair_climber's 20 Hz


def _turn(config: TurnConfig, slip: float = 0.91, tilt=lambda t: (0.0, 0.0), seconds: float = 60.0):
    """Drive a TurnAround on a kinematic robot: the belts move as commanded, the chassis turns
    ``slip`` times what the belts say. Returns (outputs, true chassis yaw rad)."""
    turn = TurnAround(GAUGE, config)
    left = right = yaw = t = 0.0
    turn.on_tracks(left, right, t)
    turn.on_chassis(*tilt(t), t)
    ok, why = turn.start(t)
    assert ok, why
    outs = []
    while t < seconds:
        out = turn.step(t)
        outs.append(out)
        if not out.turning:
            break
        belt = 0.5 * GAUGE * out.angular * DT  # m per belt, opposite directions
        left, right = left - belt, right + belt
        yaw += slip * out.angular * DT
        t += DT
        turn.on_tracks(left, right, t)
        turn.on_chassis(*tilt(t), t)
    return outs, yaw


def test_a_half_turn_ends_where_the_odometry_ratio_says():
    outs, yaw = _turn(TurnConfig(odometry_ratio=0.91), slip=0.91)
    end = outs[-1]
    assert end.done and not end.fault and end.reason.startswith("turned around: 180 deg")
    assert yaw == pytest.approx(math.pi, abs=math.radians(2.0))
    rates = [o.angular for o in outs if o.turning]
    assert max(rates) == pytest.approx(0.5) and min(rates) >= 0.25 - 1e-9  # ramped down, never stalled
    assert rates[-1] < rates[0]
    assert len(outs) * DT < 10.0  # 180 deg at 0.5 rad/s, with the ramp


def test_a_wrong_odometry_ratio_turns_the_wrong_angle():
    # the ratio is what the turn believes of the belts' slip: with none assumed, a slipping
    # robot stops short by the slip (the descent's heading keeping has that much to square)
    _, yaw = _turn(TurnConfig(odometry_ratio=1.0), slip=0.91)
    assert math.degrees(yaw) == pytest.approx(0.91 * 180.0, abs=2.0)


def test_tilting_stops_the_turn():
    outs, _ = _turn(TurnConfig(), tilt=lambda t: (0.0, math.radians(15.0) if t > 2.0 else 0.0))
    end = outs[-1]
    assert end.fault and not end.done and "tilting while turning" in end.reason
    assert end.angular == 0.0 and end.linear == 0.0


def test_stale_odometry_stops_the_turn_and_a_turn_without_it_is_refused():
    turn = TurnAround(GAUGE)
    assert turn.start(0.0) == (False, "refused: stale track odometry")
    turn.on_tracks(0.0, 0.0, 0.0)
    turn.on_chassis(0.0, 0.0, 0.0)
    assert turn.start(0.1)[0]
    assert turn.step(0.2).turning
    out = turn.step(1.0)  # no odometry since t = 0: older than sensor_timeout
    assert out.fault and "stale track odometry" in out.reason and out.angular == 0.0


def test_a_turn_that_does_not_progress_times_out():
    turn = TurnAround(GAUGE, TurnConfig(timeout=5.0))
    turn.on_tracks(0.0, 0.0, 0.0)
    turn.on_chassis(0.0, 0.0, 0.0)
    assert turn.start(0.0)[0]
    t = 0.0
    out = turn.step(t)
    while out.turning and t < 10.0:
        t += DT
        turn.on_tracks(0.0, 0.0, t)  # jammed belts
        turn.on_chassis(0.0, 0.0, t)
        out = turn.step(t)
    assert out.fault and "not turned in 5 s" in out.reason and 5.0 <= t <= 5.0 + 2 * DT


def test_a_turn_is_refused_tilted():
    turn = TurnAround(GAUGE)
    turn.on_tracks(0.0, 0.0, 0.0)
    turn.on_chassis(math.radians(20.0), 0.0, 0.0)
    ok, why = turn.start(0.0)
    assert not ok and why.startswith("refused: tilted (inclination 20.0 deg"), why


def test_a_slow_turn_rate_is_an_upper_bound():
    outs, _ = _turn(TurnConfig(rate=0.1))
    assert max(o.angular for o in outs) == pytest.approx(0.1)


def test_the_gauge_must_be_positive():
    with pytest.raises(ValueError, match="track_gauge"):
        TurnAround(0.0)
