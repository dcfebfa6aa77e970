"""Twist -> belt speeds (b2p2_core.drive): skid steering, saturation keeping the curvature."""

from __future__ import annotations

import math

import pytest

from b2p2_core import drive
from b2p2_core.robot import load_robot

R = load_robot()
B = R.track_gauge


def test_straight_and_spin_hand_computed():
    s = drive.twist_to_tracks(0.8, 0.0, B, 1.5)
    assert (s.left, s.right, s.saturated) == (0.8, 0.8, False)
    s = drive.twist_to_tracks(0.0, 2.0, B, 1.5)  # spin left: right belt forward
    assert s.left == pytest.approx(-B) and s.right == pytest.approx(B)


def test_saturation_keeps_curvature():
    v, w = 2.0, 3.0
    s = drive.twist_to_tracks(v, w, B, 1.5)
    assert s.saturated and max(abs(s.left), abs(s.right)) == pytest.approx(1.5)
    v2, w2 = drive.tracks_to_twist(s.left, s.right, B)
    assert w2 / v2 == pytest.approx(w / v)


def test_inverse_model_round_trip():
    for v, w in [(0.3, -0.7), (-1.0, 0.2), (0.0, 0.0)]:
        s = drive.twist_to_tracks(v, w, B, 10.0)
        assert drive.tracks_to_twist(s.left, s.right, B) == pytest.approx((v, w))


def test_non_finite_gives_zero_and_bad_geometry_raises():
    assert drive.twist_to_tracks(math.nan, 0.0, B, 1.5) == drive.TrackSpeeds(0.0, 0.0)
    assert drive.twist_to_tracks(0.1, math.inf, B, 1.5) == drive.TrackSpeeds(0.0, 0.0)
    with pytest.raises(ValueError):
        drive.twist_to_tracks(0.1, 0.0, 0.0, 1.5)


def test_acceleration_limit_scales_both_changes():
    prev = drive.TrackSpeeds(0.0, 0.0)
    out = drive.limit_acceleration(prev, drive.TrackSpeeds(1.0, 0.5), 2.0, 0.01)
    assert out.accel_limited and out.left == pytest.approx(0.02) and out.right == pytest.approx(0.01)
    assert drive.limit_acceleration(prev, drive.TrackSpeeds(0.01, 0.0), 2.0, 0.01).accel_limited is False
    assert drive.limit_acceleration(prev, drive.TrackSpeeds(5.0, 0.0), 0.0, 0.01).left == 5.0
