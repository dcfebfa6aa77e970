"""Hull perimeter, the tensioning law l = f(θ) (3.1-3.2), band and box bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from b2p2_core import tension
from b2p2_core.robot import load_robot

R = load_robot()
TH_T = tension.tensioned_theta_limit(R)


def disc_hull_perimeter(theta: float, el: float, n: int = 4000) -> float:
    """Independent check: perimeter of the convex hull of three sampled pulley discs (+ nothing)."""
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    circle = R.pulley_radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    pts = np.concatenate([c + circle for c in tension.axle_positions(R, theta, el)])
    hull = ConvexHull(pts)
    v = pts[hull.vertices]
    return float(np.linalg.norm(v - np.roll(v, 1, axis=0), axis=1).sum())


@pytest.mark.parametrize("theta,el", [(0.0, 0.0), (0.7, 0.1), (-1.2, 0.2), (1.5, 0.05), (0.0, 0.2)])
def test_perimeter_equals_convex_hull_of_discs(theta, el):
    assert float(tension.hull_perimeter(R, theta, el)) == pytest.approx(disc_hull_perimeter(theta, el), abs=2e-6)


def test_f_keeps_perimeter_constant_over_its_domain():
    th = np.linspace(-TH_T, TH_T, 20001)
    p = tension.hull_perimeter(R, th, tension.tensioned_elongation(R, th))
    assert np.max(np.abs(p - R.track_nominal_length)) < 1e-12


def test_f_values_domain_and_shape():
    assert float(tension.tensioned_elongation(R, 0.0)) == pytest.approx(0.10, abs=1e-12)  # YAML choice of K
    assert float(tension.tensioned_elongation(R, TH_T)) == pytest.approx(R.elongation.upper, abs=1e-12)
    assert math.degrees(TH_T) == pytest.approx(86.8, abs=0.1)
    th = np.linspace(0, TH_T, 500)
    f = tension.tensioned_elongation(R, th)
    assert np.all(np.diff(f) > 0)  # increasing in |θ|
    assert np.allclose(f, tension.tensioned_elongation(R, -th), atol=1e-15)  # even
    assert np.all(f >= R.elongation.lower)
    # the scalar version used by the servo agrees
    assert all(tension.tensioned_elongation_scalar(R, t) == pytest.approx(float(v), abs=1e-14) for t, v in zip(th, f))


def test_elongation_band_contains_f_and_maps_to_limits():
    for th in np.linspace(-1.5, 1.5, 31):
        lo, hi = tension.elongation_band(R, th)
        assert lo < float(tension.tensioned_elongation(R, th)) < hi
        if lo > R.elongation.lower:
            assert float(tension.hull_perimeter(R, th, lo)) == pytest.approx(R.track_min_length, abs=1e-12)
        if hi < R.elongation.upper:
            assert float(tension.hull_perimeter(R, th, hi)) == pytest.approx(R.track_max_length, abs=1e-12)


def test_perimeter_monotone_in_l_and_abs_theta():
    th, el = np.meshgrid(np.linspace(-1.5, 1.5, 301), np.linspace(0, 0.2, 201), indexing="ij")
    p = tension.hull_perimeter(R, th, el)
    assert np.all(np.diff(p, axis=1) > 0)
    assert np.all(np.diff(p[150:], axis=0) < 0) and np.all(np.diff(p[:151], axis=0) > 0)


def test_box_bounds_are_exact_against_a_dense_grid():
    rng = np.random.default_rng(5)
    for _ in range(200):
        ta, tb = np.sort(rng.uniform(-1.5, 1.5, 2))
        la, lb = np.sort(rng.uniform(0, 0.2, 2))
        gth, gl = np.meshgrid(np.linspace(ta, tb, 41), np.linspace(la, lb, 41), indexing="ij")
        grid = tension.hull_perimeter(R, np.append(gth, 0.0 if ta <= 0 <= tb else ta), np.append(gl, la))
        lo, hi = tension.perimeter_box_bounds(R, ta, tb, la, lb)
        assert lo <= grid.min() + 1e-12 and grid.max() <= hi + 1e-12
        inside = tension.hull_perimeter(R, gth, gl)
        assert inside.min() == pytest.approx(lo, abs=1e-12)  # attained at a corner
        if not (ta <= 0 <= tb):
            assert inside.max() == pytest.approx(hi, abs=1e-12)


def test_box_band_makes_feasible_boxes():
    rng = np.random.default_rng(6)
    for _ in range(200):
        ta, tb = np.sort(rng.uniform(-1.5, 1.5, 2))
        lo, hi = tension.box_elongation_band(R, ta, tb)
        if lo > hi:
            continue
        pmin, pmax = tension.perimeter_box_bounds(R, ta, tb, lo, hi)
        assert pmin >= R.track_min_length - 1e-12 and pmax <= R.track_max_length + 1e-12


def test_the_slack_belly_sags_on_the_ellipse_of_its_slack_capped_and_tapered():
    span, cap, taper = 0.32, 0.04, 0.10
    s = np.linspace(0.0, span, 321)
    sag = tension.belly_sag(span, 0.01, s)
    # a point of the belt T1-N-T2, of length span + slack: |T1 N| + |N T2| = span + slack
    n = np.stack([s, sag], -1)
    assert np.allclose(np.hypot(*n.T) + np.hypot(*(n - [span, 0.0]).T), span + 0.01, atol=1e-12)
    assert tension.belly_sag(span, 0.01) == pytest.approx(math.sqrt(0.165**2 - 0.16**2))
    assert float(tension.belly_sag(span, 0.0)) == 0.0 and float(tension.belly_sag(span, -0.01)) == 0.0
    hug = tension.belly_hug_depth(span, 0.01, s, cap, taper)
    assert hug.max() == pytest.approx(cap) and hug[0] == 0.0 and hug[-1] == 0.0
    assert tension.belly_hug_depth(span, 0.01, 0.05, cap, taper) == pytest.approx(0.5 * cap)  # the taper
    assert np.all(hug <= sag + 1e-15)
    assert np.all(tension.belly_hug_depth(span, 0.0, s, cap, taper) == 0.0)  # taut: rigid
