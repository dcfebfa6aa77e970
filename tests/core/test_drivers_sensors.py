"""SHARP calibration curves and inclinometer models."""

from __future__ import annotations

import math

import pytest

from b2p2_core.sensors.inclinometer import DualAxisInclinometer, SingleAxisInclinometer, quaternion_from_rpy
from b2p2_core.sensors.sharp import DEFAULT_FRONT_MODELS, SharpCurve, known_models


@pytest.mark.parametrize("model", known_models())
def test_sharp_inverse_round_trip(model):
    c = SharpCurve.from_datasheet(model)
    n = 200
    for k in range(n + 1):
        d = c.min_range + (c.max_range - c.min_range) * k / n
        assert c.voltage_to_distance(c.distance_to_voltage(d)) == pytest.approx(d, rel=1e-9, abs=1e-12)
        assert c.variance(d) > 0


@pytest.mark.parametrize("model", known_models())
def test_sharp_rep117_classes(model):
    c = SharpCurve.from_datasheet(model)
    assert c.voltage_to_distance(math.nan) != c.voltage_to_distance(math.nan)  # NaN
    assert math.isnan(c.voltage_to_distance(4.9))                      # above any SHARP output
    assert math.isnan(c.voltage_to_distance(-0.1))
    assert c.voltage_to_distance(c.voltage_at_min_range + 0.05) == -math.inf
    assert c.voltage_to_distance(c.voltage_at_max_range - 0.02) == math.inf
    assert c.voltage_to_distance(c.distance_to_voltage(math.inf)) == math.inf
    # the fold-back below the peak is the physical ambiguity: a very close target reads far
    assert c.distance_to_voltage(0.5 * c.peak_distance) < c.peak_voltage


def test_sharp_monotonic_and_datasheet_anchors():
    c = SharpCurve.from_datasheet("GP2Y0A21YK0F")
    assert c.distance_to_voltage(0.10) == pytest.approx(2.30)
    assert c.distance_to_voltage(0.80) == pytest.approx(0.41)
    vs = [c.distance_to_voltage(0.1 + 0.001 * k) for k in range(701)]
    assert all(b < a for a, b in zip(vs, vs[1:]))
    lo = min(SharpCurve.from_datasheet(m).min_range for m in DEFAULT_FRONT_MODELS)
    hi = max(SharpCurve.from_datasheet(m).max_range for m in DEFAULT_FRONT_MODELS)
    assert (lo, hi) == (0.03, 0.80)  # "3 to 80 cm together" (thesis chapter 5)


def test_sharp_yaml_override():
    c = SharpCurve.from_dict({"model": "GP2D12", "max_range": 0.6, "noise_voltage": 0.05})
    assert c.max_range == 0.6 and c.voltage_to_distance(c.distance_to_voltage(0.7)) == math.inf
    custom = SharpCurve.from_dict({"model": "mine", "points": [[0.05, 3.0], [0.1, 2.0], [0.3, 1.0], [0.5, 0.5]]})
    assert custom.min_range == 0.05 and custom.voltage_to_distance(1.0) == pytest.approx(0.3)
    with pytest.raises(ValueError):
        SharpCurve.from_dict({"model": "GP2D12", "bogus": 1})
    with pytest.raises(ValueError):
        SharpCurve.from_dict({"points": [[0.1, 1.0], [0.2, 2.0], [0.3, 3.0]]})
    with pytest.raises(KeyError):
        SharpCurve.from_datasheet("GP2XXX")


def test_dual_axis_round_trip_with_cross_axis():
    inc = DualAxisInclinometer.from_dict({"offset": [1010, 1030], "sensitivity": [800, 830],
                                          "cross_axis": [1.0, 0.03, -0.02, 1.0]})
    for roll in (-0.8, -0.2, 0.0, 0.3, 0.9):
        for pitch in (-1.2, -0.4, 0.0, 0.5, 1.1):
            r, p, clipped = inc.raw_to_angles(*inc.angles_to_raw(roll, pitch))
            assert (r, p) == (pytest.approx(roll, abs=1e-9), pytest.approx(pitch, abs=1e-9)) and not clipped
    # saturated reading: clipped, flagged, finite
    r, p, clipped = inc.raw_to_angles(2047, 0)
    assert clipped and math.isfinite(r) and math.isfinite(p)
    vr, vp = inc.angle_variance(0.1, 0.2)
    assert 0 < vr < 1e-4 and 0 < vp < 1e-4


def test_single_axis_and_quaternion():
    inc = SingleAxisInclinometer.from_dict({"offset": 1000, "sensitivity": 819})
    g, c = inc.raw_to_gamma(inc.gamma_to_raw(0.7))
    assert g == pytest.approx(0.7) and not c
    x, y, z, w = quaternion_from_rpy(0.0, -0.7)
    assert (x, z) == (0.0, 0.0) and y == pytest.approx(-math.sin(0.35)) and w == pytest.approx(math.cos(0.35))
    with pytest.raises(ValueError):
        SingleAxisInclinometer.from_dict({"sensitivity": 0})
