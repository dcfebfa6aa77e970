"""The compiled rest loop of the quasi-static simulator against the vectorised hull model.

The oracle is written from the model's public pieces (``axles``, ``lower_envelope``) in
plain numpy, one (pose, column) pair per element, independently of the kernel's loop.
"""

from __future__ import annotations

import numpy as np
import pytest

from b2p2_core.climbing.model import PlanarRobot, axles, lower_envelope
from b2p2_core.climbing.rest_kernel import EPS_COL, NO_PIECE, rest_columns
from b2p2_core.climbing.stairsets import StairBatch, random_stairs

CONTACT_TOL = 0.003


def oracle(m: PlanarRobot, xs, zs, lo, hi, a, b, h):
    """(z, front_angle, front_x, drive_angle, belly_s) of poses (B,K) from lower_envelope."""
    ncol = a.shape[1]
    xstar = np.take_along_axis(xs, np.argmin(zs, -1)[..., None], -1)  # (B,K,1)
    ae = (a + EPS_COL)[:, None, :]
    xe = np.minimum(np.maximum(xstar, ae), b[:, None, :])  # (B,K,C)
    g, slope = lower_envelope(xs, zs, m.r, xe)
    valid = (ae <= hi[..., None]) & (b[:, None, :] >= lo[..., None])
    lift = np.where(valid, h[:, None, :] - g, -np.inf)
    z = lift.max(-1)
    contact = lift >= z[..., None] - CONTACT_TOL
    ang = np.where(contact, np.arctan(slope), 0.0)
    cx = np.where(contact, xe, -np.inf)
    fidx = np.argmax(cx, -1)[..., None]
    front_x = np.take_along_axis(cx, fidx, -1)[..., 0]
    front_angle = np.take_along_axis(ang, fidx, -1)[..., 0]
    climbable = contact & (ang <= m.calibration.max_climb_angle)
    cd = np.where(climbable, xe, -np.inf)
    didx = np.argmax(cd, -1)[..., None]
    drive = np.where(climbable.any(-1), np.take_along_axis(ang, didx, -1)[..., 0], 0.0)
    # the belly span A1-A2 offset by r: a nosing (column left end) on it between its tangent points
    dx, dz = xs[..., 1] - xs[..., 0], zs[..., 1] - zs[..., 0]
    n = np.hypot(dx, dz)
    ax0 = xs[..., 0] + m.r * dz / n
    span = (xs[..., 1] + m.r * dz / n) - ax0
    u = (xe - ax0[..., None]) / span[..., None]
    on_edge = np.abs(g - (zs[..., :1] - m.r * dx[..., None] / n[..., None]
                          + (xe - ax0[..., None]) * (dz / dx)[..., None])) < 1e-9
    nosing = contact & on_edge & (xstar < ae) & (u > 0) & (u < 1) & (span[..., None] > 0)
    belly = np.where(nosing, u * m.l1, np.inf).min(-1)
    return z, front_angle, front_x, drive, np.where(np.isfinite(belly), belly, np.nan), ncol


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rest_kernel_equals_the_vectorised_hull_model_on_random_poses_and_stairs(seed):
    m = PlanarRobot.from_robot()
    rng = np.random.default_rng(seed)
    stairs = random_stairs(40, seed=100 + seed, rise=(0.10, 0.30), run=(0.15, 0.32))
    st = StairBatch.from_stairs(stairs)
    bsz, kc = len(stairs), 12
    # poses from the floor to the stair's middle, nose-up and nose-down, every front posture
    x1 = st.first_riser[:, None] - rng.uniform(-0.6, 0.5, (bsz, kc))
    beta = rng.uniform(-0.6, 1.2, (bsz, kc))
    theta = rng.uniform(m.theta_min, m.theta_max, (bsz, 1))
    l = m.relaxed_elongation(theta)
    xs, zs = axles(m, x1, np.zeros_like(x1), beta, theta, l)
    lo, hi = xs.min(-1) - m.r, xs.max(-1) + m.r
    j0 = np.clip((st.b < (x1.min(-1) - 0.15)[:, None]).sum(-1), 0, st.a.shape[1] - 8)
    cols = j0[:, None] + np.arange(8)
    rr = np.arange(bsz)[:, None]
    a, b, h = st.a[rr, cols], st.b[rr, cols], st.h[rr, cols]
    got = rest_columns(xs, zs, lo, hi, a, b, h, m.r, CONTACT_TOL, m.calibration.max_climb_angle, m.l1, True)
    want = oracle(m, xs, zs, lo, hi, a, b, h)
    z, front_angle, front_x, drive, belly = got
    assert np.isfinite(z).mean() > 0.9  # the poses are over the stair: they rest on it
    np.testing.assert_array_equal(z, want[0])
    np.testing.assert_array_equal(front_x, want[2])
    np.testing.assert_allclose(front_angle, want[1], rtol=0, atol=1e-15)  # libm atan vs numpy's: 1 ulp
    np.testing.assert_allclose(drive, want[3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(belly, want[4], rtol=0, atol=1e-12)
    assert np.isfinite(belly).any() and (drive != 0).any() and (front_angle > 0.3).any()


def test_rest_kernel_without_belly_and_with_no_column_under_the_robot():
    m = PlanarRobot.from_robot()
    xs, zs = axles(m, np.array([[0.0]]), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)),
                   m.relaxed_elongation(np.zeros((1, 1))))
    lo, hi = xs.min(-1) - m.r, xs.max(-1) + m.r
    a, b, h = np.array([[5.0]]), np.array([[6.0]]), np.array([[0.0]])  # the only column is far ahead
    z, fa, fx, da, belly = rest_columns(xs, zs, lo, hi, a, b, h, m.r, CONTACT_TOL, 1.0, m.l1, False)
    assert z[0, 0] == -np.inf and da[0, 0] == 0.0 and np.isnan(belly).all()
    assert NO_PIECE == 6
