"""CoG (3.24), ZMP (3.30, B.4-B.7), support polygon and static margin."""

from __future__ import annotations

import math

import numpy as np
import pytest

from b2p2_core import kinematics as kin
from b2p2_core import stability as st
from b2p2_core.robot import load_robot

R = load_robot()
M = np.array([R.chassis.mass, R.front_solid.mass, R.extension.mass])
G = st.GRAVITY


def test_cog_flat_hand_computed():
    el = 0.1
    x = (M[0] * 0.160894 + M[1] * (R.axle_1_2 + 0.104083) + M[2] * (R.axle_1_2 + el + 0.15268)) / M.sum()
    y = (M[0] * 0.002784 + M[1] * -0.014127 + M[2] * 0.00001) / M.sum()
    z = (M[0] * 0.034997 + M[1] * -0.000723 + M[2] * 0.00009) / M.sum()
    assert np.allclose(st.centre_of_gravity(R, kin.q_from_planar(elongation=el)), [x, y, z], atol=1e-9)


def test_zmp_at_rest_is_cog_projection():
    rng = np.random.default_rng(3)
    for _ in range(30):
        q = rng.uniform(-0.6, 0.6, 8)
        q[7] = rng.uniform(0, 0.2)
        z = st.zmp(R, q, np.zeros(8), np.zeros(8), ground_height=rng.uniform(-1, 1))
        assert np.allclose(z, st.centre_of_gravity(R, q)[:2], atol=1e-7)


def test_zmp_constant_velocity_is_cog_projection():
    q = kin.q_from_planar(theta=0.4, elongation=0.15)
    qd = np.array([0.5, -0.2, 0.0, 0, 0, 0, 0, 0])  # translation only
    assert np.allclose(st.zmp(R, q, qd, np.zeros(8)), st.centre_of_gravity(R, q)[:2], atol=1e-7)


def test_zmp_forward_acceleration_hand_computed():
    q = kin.q_from_planar(theta=0.3, elongation=0.1, z=0.06)
    acc = 2.0
    qdd = np.zeros(8)
    qdd[0] = acc  # thesis x: forward (REP 103 +x)
    g = st.centre_of_gravity(R, q)
    z = st.zmp(R, q, np.zeros(8), qdd, ground_height=0.0)
    assert z[0] == pytest.approx(g[0] - g[2] * acc / G, abs=1e-6)
    assert z[1] == pytest.approx(g[1], abs=1e-7)


def test_zmp_vertical_acceleration_keeps_x_but_free_fall_raises():
    q = kin.q_from_planar(theta=0.3, elongation=0.1)
    qdd = np.zeros(8)
    qdd[2] = 3.0
    assert np.allclose(st.zmp(R, q, np.zeros(8), qdd), st.centre_of_gravity(R, q)[:2], atol=1e-6)
    qdd[2] = -G - 1.0
    with pytest.raises(ValueError):
        st.zmp(R, q, np.zeros(8), qdd)


def test_zmp_front_part_angular_acceleration_hand_computed():
    """Base fixed, θ = 0, θ̇ = 0, θ̈ = a: S2 and S3 turn about axle 2 (about −y)."""
    a = 5.0
    el = 0.1
    q = kin.q_from_planar(elongation=el)
    qdd = np.zeros(8)
    qdd[6] = a
    c2 = np.array(R.front_solid.cog) + [R.axle_1_2, 0, 0]
    c3 = np.array(R.extension.cog) + [R.axle_1_2 + el, 0, 0]
    c1 = np.array(R.chassis.cog)
    axle2 = np.array([R.axle_1_2, 0, 0])
    acc = [np.zeros(3)]
    for c in (c2, c3):
        r = c - axle2
        acc.append(np.array([-r[2] * a, 0.0, r[0] * a]))  # d²/dt² of R_y(−θ) r at θ = θ̇ = 0
    pos = [c1, c2, c3]
    fz = sum(M[i] * (acc[i][2] + G) for i in range(3))
    hdot_y = -(R.front_solid.inertia[3] + R.extension.inertia[3]) * a
    hdot_x = -(R.front_solid.inertia[1] + R.extension.inertia[1]) * a  # ixy couples ω_y into H_x
    zx = (sum(M[i] * pos[i][0] * (acc[i][2] + G) for i in range(3))
          - sum(M[i] * pos[i][2] * acc[i][0] for i in range(3)) - hdot_y) / fz
    zy = (sum(M[i] * pos[i][1] * (acc[i][2] + G) for i in range(3))
          - sum(M[i] * pos[i][2] * acc[i][1] for i in range(3)) + hdot_x) / fz
    z = st.zmp(R, q, np.zeros(8), qdd)
    assert z[0] == pytest.approx(zx, abs=1e-6)
    assert z[1] == pytest.approx(zy, abs=1e-6)
    # and it really moved away from the CoG projection (the test can fail)
    assert abs(z[0] - st.centre_of_gravity(R, q)[0]) > 1e-3


def test_zmp_trajectory_static_and_ramp():
    t = np.linspace(0, 1, 21)
    q0 = kin.q_from_planar(theta=0.2, elongation=0.1)
    qs = np.tile(q0, (21, 1))
    assert np.allclose(st.zmp_trajectory(R, t, qs), st.centre_of_gravity(R, q0)[:2], atol=1e-7)
    qs[:, 0] = 0.5 * 1.5 * t ** 2  # constant forward acceleration 1.5 m/s²
    z = st.zmp_trajectory(R, t, qs)
    g = np.array([st.centre_of_gravity(R, q) for q in qs])
    assert np.allclose(z[:, 0], g[:, 0] - g[:, 2] * 1.5 / G, atol=1e-6)
    with pytest.raises(ValueError):
        st.zmp_trajectory(R, t[:2], qs[:2])


def test_support_polygon_flat_hand_computed():
    el = 0.1
    q = kin.q_from_planar(z=R.pulley_radius, elongation=el)
    contacts = st.flat_ground_contacts(R, q)
    assert len(contacts) == 6
    poly = st.support_polygon(contacts)
    half = 0.5 * R.track_gauge
    xs, ys = sorted(set(np.round(poly[:, 0], 9))), sorted(set(np.round(poly[:, 1], 9)))
    assert xs == pytest.approx([0.0, R.axle_1_2 + R.axle_2_3_min + el]) and ys == pytest.approx([-half, half])
    g = st.centre_of_gravity(R, q)
    expected = min(g[0], R.axle_1_2 + R.axle_2_3_min + el - g[0], half - abs(g[1]))
    assert st.static_stability_margin(R, q) == pytest.approx(expected, abs=1e-9)


def test_support_polygon_front_lifted_uses_two_axles():
    q = kin.q_from_planar(z=R.pulley_radius, theta=0.6, elongation=0.1)
    poly = st.support_polygon(st.flat_ground_contacts(R, q))
    assert poly[:, 0].max() == pytest.approx(R.axle_1_2)
    g = st.centre_of_gravity(R, q)
    assert st.static_stability_margin(R, q) == pytest.approx(min(g[0], R.axle_1_2 - g[0], 0.155 - abs(g[1])))


def test_margin_sign_and_degenerate_polygons():
    square = st.support_polygon([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]])
    assert len(square) == 4
    assert st.stability_margin([0.5, 0.5], square) == pytest.approx(0.5)
    assert st.stability_margin([2.0, 0.5], square) == pytest.approx(-1.0)
    assert st.stability_margin([0.5, 0.5], [[0, 0], [1, 0]]) == pytest.approx(-0.5)
    assert st.stability_margin([0, 3], [[0, 0]]) == pytest.approx(-3.0)
    assert st.stability_margin([0, 0], np.zeros((0, 2))) == -math.inf


def test_rear_tipping_posture_has_negative_margin():
    """Chassis pitched nose up on its rear pulley alone: CoG ahead of the only contact line."""
    q = kin.q_from_planar(z=R.pulley_radius, inclination=0.5, elongation=0.1)
    assert st.static_stability_margin(R, q) < 0.0
