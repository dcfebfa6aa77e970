"""Geometric model (Table 3.2, A.2): hand-computed postures and frame conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from b2p2_core import kinematics as kin
from b2p2_core import tension
from b2p2_core.robot import load_robot

R = load_robot()
L1, L2 = R.axle_1_2, R.axle_2_3_min


def rot_x(a):
    m = np.eye(4)
    m[1:3, 1:3] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
    return m


def rot_z(a):
    m = np.eye(4)
    m[0:2, 0:2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
    return m


def trans(axis, d):
    m = np.eye(4)
    m[axis, 3] = d
    return m


@pytest.mark.parametrize("a,d,t,r", [(0.3, 0.1, -0.7, 0.2), (-math.pi / 2, 0.0, math.pi / 2, 1.3), (1.0, -2.0, 3.0, 0.0)])
def test_dh_matrix_is_rotx_transx_rotz_transz(a, d, t, r):
    expected = rot_x(a) @ trans(0, d) @ rot_z(t) @ trans(2, r)
    assert np.allclose(kin.dh_matrix(a, d, t, r), expected, atol=1e-15)


def test_table_3_2_rows():
    rows = kin.dh_table(R, [1, 2, 3, 0.1, 0.2, 0.3, 0.4, 0.05])
    assert [r[0] for r in rows] == [1, 1, 1, 0, 0, 0, 0, 1]
    assert rows[6][2] == L1 and rows[7][4] == pytest.approx(L2 + 0.05)
    assert rows[4][3] == pytest.approx(0.2 - math.pi / 2) and rows[6][3] == pytest.approx(0.4 + math.pi / 2)


def test_composed_frames_at_zero():
    f = kin.dh_frames(R, np.zeros(8))
    # R6: x6 forward (+y0), y6 up (+z0), z6 right (+x0) -- the robot faces R0's +y.
    assert np.allclose(f[5][:3, :3], [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)
    # R7 on axle 2: x7 up, y7 backward, z7 right.
    assert np.allclose(f[6][:3, 3], [0, L1, 0])
    assert np.allclose(f[6][:3, :3], [[0, 0, 1], [0, -1, 0], [1, 0, 0]], atol=1e-15)
    # R8 on axle 3: x8 up, y8 right, z8 forward.
    assert np.allclose(f[7][:3, 3], [0, L1 + L2, 0])
    assert np.allclose(f[7][:3, :3], [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-15)


def test_link_frames_at_zero_are_rep103_axes():
    lf = kin.link_frames(R, kin.q_from_planar(elongation=0.08))
    for frame, origin in ((lf.base_link, [0, 0, 0]), (lf.front_link, [L1, 0, 0]),
                          (lf.extension_link, [L1 + 0.08, 0, 0])):
        assert np.allclose(frame[:3, :3], np.eye(3), atol=1e-15)
        assert np.allclose(frame[:3, 3], origin, atol=1e-15)


@pytest.mark.parametrize("q,expected", [
    # flat, l = 0
    (kin.q_from_planar(), [[0, 0, 0], [L1, 0, 0], [L1 + L2, 0, 0]]),
    # front part vertical, l = 0.1
    (kin.q_from_planar(theta=math.pi / 2, elongation=0.1), [[0, 0, 0], [L1, 0, 0], [L1, 0, L2 + 0.1]]),
    # thesis x = 1 (forward), y = 2 (to the right: REP 103 y = -2), z = 0.5
    (np.array([1, 2, 0.5, 0, 0, 0, 0, 0]), [[1, -2, 0.5], [1 + L1, -2, 0.5], [1 + L1 + L2, -2, 0.5]]),
    # nose up by beta = 0.3 rad
    (kin.q_from_planar(inclination=0.3), [[0, 0, 0], [L1 * math.cos(0.3), 0, L1 * math.sin(0.3)],
                                          [(L1 + L2) * math.cos(0.3), 0, (L1 + L2) * math.sin(0.3)]]),
    # yaw alpha = +90 deg: facing REP 103 +y (turned left)
    (kin.q_from_planar(yaw=math.pi / 2), [[0, 0, 0], [0, L1, 0], [0, L1 + L2, 0]]),
    # beta = 0.3 and theta = -0.3: the front part level again, the chassis nose up
    (kin.q_from_planar(inclination=0.3, theta=-0.3),
     [[0, 0, 0], [L1 * math.cos(0.3), 0, L1 * math.sin(0.3)],
      [L1 * math.cos(0.3) + L2, 0, L1 * math.sin(0.3)]]),
])
def test_pulley_centres_hand_computed(q, expected):
    assert np.allclose(kin.pulley_centres(R, q), expected, atol=1e-12)


def test_roll_gamma_positive_lowers_the_right_side():
    lf = kin.link_frames(R, kin.q_from_planar(roll=0.3))
    assert np.allclose(lf.base_link[:3, 1], [0, math.cos(0.3), math.sin(0.3)], atol=1e-12)  # left side up


def test_planar_pulleys_match_tension_geometry():
    rng = np.random.default_rng(1)
    for _ in range(50):
        th, el = rng.uniform(-1.5, 1.5), rng.uniform(0, 0.2)
        p = kin.pulley_centres(R, kin.q_from_planar(theta=th, elongation=el))
        ax = tension.axle_positions(R, th, el)
        assert np.allclose(p[:, [0, 2]], ax, atol=1e-12) and np.allclose(p[:, 1], 0, atol=1e-12)
        assert np.allclose(p, kin.pulley_centres_in_base(R, th, el), atol=1e-12)


def test_cogs_agree_with_appendix_b3_in_dh_frames():
    """The YAML's link-frame CoGs are B.3's R6/R7 coordinates: check through T6, T7 at random q."""
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.uniform(-1, 1, 8)
        q[7] = rng.uniform(0, 0.2)
        f = kin.dh_frames(R, q)
        g = kin.solid_cogs(R, q)
        g1 = kin.W_FROM_R0 @ f[5] @ np.array([0.160894, 0.034997, -0.002784, 1.0])
        g2 = kin.W_FROM_R0 @ f[6] @ np.array([-0.000723, -0.104083, 0.014127, 1.0])
        assert np.allclose(g[0], g1[:3], atol=1e-9)
        assert np.allclose(g[1], g2[:3], atol=1e-9)


def test_extension_cog_on_the_front_part_behind_axle_3():
    q = kin.q_from_planar(theta=0.5, elongation=0.12)
    g3 = kin.solid_cogs(R, q)[2]
    axle2, axle3 = kin.pulley_centres(R, q)[1:]
    u = (axle3 - axle2) / np.linalg.norm(axle3 - axle2)
    assert float((g3 - axle2) @ u) == pytest.approx(0.12 + 0.15268, abs=1e-6)
    assert float((axle3 - g3) @ u) == pytest.approx(L2 - 0.15268, abs=1e-6)


def test_bad_q_shape():
    with pytest.raises(ValueError):
        kin.dh_frames(R, [0, 0, 0])
