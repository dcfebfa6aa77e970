"""Geometric model of B2P2 (thesis §3.2.1, Table 3.2, Appendix A).

B2P2 is modelled as a manipulator with q = [x, y, z, α, γ, β, θ, l] (3.5): three
prismatic joints for the position, three revolute joints for the orientation, the
front-part revolute joint θ and the lead-screw prismatic joint l. Each row j of
Table 3.2 gives (σ_j, α_j, d_j, θ_j, r_j) and Appendix A's modified convention

    T_{j-1,j} = Rot_x(α_j) · Trans_x(d_j) · Rot_z(θ_j) · Trans_z(r_j)        (A.2)

Composing the table (checked in tests/core/test_tension_kinematics.py) gives:

* R0 has z0 up; the robot at α = 0 faces R0's +y; q1 = x translates along y0
  (forward), q2 = y along x0 (the robot's right), q3 = z along z0 (up).
* α (q4) turns about z0 (yaw, > 0 to the left), γ (q5) about the forward axis (roll,
  > 0 right side down), β (q6) about the lateral axis (pitch, > 0 nose UP: the
  thesis's "inclination", the negative of the REP 103 pitch). The thesis text names
  q4..q6 "roulis, lacet, tangage"; the table makes them yaw, roll, pitch in that order.
* R6 (chassis, origin on axle 1): x6 forward, y6 up, z6 right.
  R7 (front part, origin on axle 2 = L1 along x6): x7 up, y7 backward, z7 right (θ = 0).
  R8 (origin on axle 3 = L2 + l along z8): x8 up, y8 right, z8 forward (θ = 0).
  θ > 0 lifts the front part.

This module also gives the REP 103 view used everywhere else in the project: a world
frame W (x forward at α = 0, y left, z up; W = R0 rotated by −90° about z0) and the
URDF link frames base_link (axle 1), front_link (axle 2), extension_link (axle 2 + l on
the front part, its pulley at x = L2), whose axes follow the conversions of the robot
YAML header. All lengths in m, angles in rad.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .robot import Robot

FloatArray = NDArray[np.float64]

HALF_PI = 0.5 * np.pi
JOINT_NAMES = ("x", "y", "z", "alpha", "gamma", "beta", "theta", "elongation")

# W (REP 103 world) <- R0: x_w = y0, y_w = -x0, z_w = z0.
W_FROM_R0: FloatArray = np.array(
    [[0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)

# Rotation part of T(R_j -> link) for the three solids (columns: link axes in R_j).
# base_link (x, y, z) = (x6, -z6, y6); front_link = (-y7, -z7, x7); extension_link = (z8, -y8, x8).
_R6_LINK = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
_R7_LINK = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
_R8_LINK = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])


def dh_matrix(alpha: float, d: float, theta: float, r: float) -> FloatArray:
    """Appendix A's transform T_{j-1,j} (A.2) as a 4×4 homogeneous matrix."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array([
        [ct, -st, 0.0, d],
        [ca * st, ca * ct, -sa, -r * sa],
        [sa * st, sa * ct, ca, r * ca],
        [0.0, 0.0, 0.0, 1.0],
    ])


def dh_table(robot: Robot, q: ArrayLike) -> list[tuple[int, float, float, float, float]]:
    """Table 3.2 evaluated at q: rows (σ_j, α_j, d_j, θ_j, r_j), j = 1..8 (σ = 1: prismatic)."""
    x, y, z, al, ga, be, th, el = (float(v) for v in _q(q))
    return [
        (1, -HALF_PI, 0.0, HALF_PI, x),
        (1, HALF_PI, 0.0, HALF_PI, y),
        (1, -HALF_PI, 0.0, -HALF_PI, z),
        (0, 0.0, 0.0, al, 0.0),
        (0, -HALF_PI, 0.0, ga - HALF_PI, 0.0),
        (0, -HALF_PI, 0.0, be - HALF_PI, 0.0),
        (0, 0.0, robot.axle_1_2, th + HALF_PI, 0.0),
        (1, HALF_PI, 0.0, 0.0, robot.axle_2_3_min + el),
    ]


def dh_frames(robot: Robot, q: ArrayLike) -> FloatArray:
    """T_{0,j} for j = 1..8 (array (8, 4, 4)), frames R_j in R0 (A.1)."""
    out = np.empty((8, 4, 4))
    m = np.eye(4)
    for j, (_, a, d, t, r) in enumerate(dh_table(robot, q)):
        m = m @ dh_matrix(a, d, t, r)
        out[j] = m
    return out


def _q(q: ArrayLike) -> FloatArray:
    arr = np.asarray(q, dtype=float).reshape(-1)
    if arr.shape != (8,):
        raise ValueError(f"q must have 8 entries [x, y, z, alpha, gamma, beta, theta, l], got {arr.shape}")
    return arr


def q_from_planar(x: float = 0.0, z: float = 0.0, inclination: float = 0.0, theta: float = 0.0,
                  elongation: float = 0.0, yaw: float = 0.0, lateral: float = 0.0,
                  roll: float = 0.0) -> FloatArray:
    """q from REP 103-style quantities: x forward, z up, inclination β (nose up > 0), θ, l.

    ``lateral`` is the REP 103 y of axle 1 (left > 0), i.e. the thesis y = −lateral.
    ``yaw`` (about z, left > 0) is α; ``roll`` (right side down > 0) is γ.
    """
    return np.array([x, -lateral, z, yaw, roll, inclination, theta, elongation], dtype=float)


@dataclass(frozen=True)
class LinkFrames:
    """REP 103 link frames of the three solids in the world frame W (4×4 each)."""

    base_link: FloatArray       # solid S1, origin axle 1
    front_link: FloatArray      # solid S2, origin axle 2
    extension_link: FloatArray  # solid S3, origin axle 2 + l along the front part


def _link(t0j: FloatArray, rot: FloatArray, offset_in_link: FloatArray | None = None) -> FloatArray:
    m = np.eye(4)
    m[:3, :3] = t0j[:3, :3] @ rot
    m[:3, 3] = t0j[:3, 3]
    if offset_in_link is not None:
        m[:3, 3] = m[:3, 3] + m[:3, :3] @ offset_in_link
    return W_FROM_R0 @ m


def link_frames(robot: Robot, q: ArrayLike) -> LinkFrames:
    """base_link, front_link and extension_link in W from q."""
    f = dh_frames(robot, q)
    return LinkFrames(
        base_link=_link(f[5], _R6_LINK),
        front_link=_link(f[6], _R7_LINK),
        # R8's origin is axle 3; extension_link sits L2 behind it along the front part.
        extension_link=_link(f[7], _R8_LINK, np.array([-robot.axle_2_3_min, 0.0, 0.0])),
    )


def pulley_centres(robot: Robot, q: ArrayLike) -> FloatArray:
    """Axles 1, 2, 3 (pulley centres on the robot's mid-plane) in W, array (3, 3), m."""
    f = dh_frames(robot, q)
    return (W_FROM_R0[:3, :3] @ f[[5, 6, 7], :3, 3].T).T + W_FROM_R0[:3, 3]


def solid_cogs(robot: Robot, q: ArrayLike) -> FloatArray:
    """Centres of gravity of S1 (chassis), S2 (front part), S3 (extension) in W, (3, 3), m.

    The CoGs of the robot YAML are given in each link frame (thesis B.3 converted).
    """
    lf = link_frames(robot, q)
    out = np.empty((3, 3))
    for i, (frame, inert) in enumerate(((lf.base_link, robot.chassis), (lf.front_link, robot.front_solid),
                                        (lf.extension_link, robot.extension))):
        out[i] = frame[:3, :3] @ np.asarray(inert.cog) + frame[:3, 3]
    return out


class PlanarPose(NamedTuple):
    """A planar posture's trigonometry, axle 2 and the three solids' CoGs in W (x, z), m."""

    cb: FloatArray  # cos, sin of the chassis inclination beta (nose-up)
    sb: FloatArray
    cf: FloatArray  # cos, sin of the front part's inclination beta + theta
    sf: FloatArray
    x2: FloatArray  # axle 2
    z2: FloatArray
    chassis: tuple[FloatArray, FloatArray]    # S1 CoG
    front: tuple[FloatArray, FloatArray]      # S2 CoG
    extension: tuple[FloatArray, FloatArray]  # S3 CoG


def planar_pose(x1: ArrayLike, z1: ArrayLike, beta: ArrayLike, theta: ArrayLike, l: ArrayLike, l1: float,
                cog_chassis: tuple[float, float], cog_front: tuple[float, float],
                cog_ext: tuple[float, float]) -> PlanarPose:
    """:func:`solid_cogs` restricted to planar postures (no yaw, roll or lateral offset), vectorised.

    Axle 1 at (x1, z1), the chassis pitched nose-up by beta, axle 2 ``l1`` ahead along it,
    the front part turned by beta + theta, the extension ``l`` further along it (m, rad, any
    broadcastable shapes). The CoGs are (x, z) in each solid's frame: base_link at axle 1,
    front_link at axle 2, extension_link at axle 2 + l. The one implementation of the planar
    CoG: the quasi-static stair simulator and the bag analysis both use it.
    """
    beta = np.asarray(beta, dtype=float)
    cb, sb = np.cos(beta), np.sin(beta)
    a = beta + theta
    cf, sf = np.cos(a), np.sin(a)
    x2 = x1 + l1 * cb
    z2 = z1 + l1 * sb
    cx, cz = cog_chassis
    fx, fz = cog_front
    ex, ez = cog_ext
    ex = ex + np.asarray(l, dtype=float)
    return PlanarPose(cb, sb, cf, sf, x2, z2,
                      (x1 + cx * cb - cz * sb, z1 + cx * sb + cz * cb),
                      (x2 + fx * cf - fz * sf, z2 + fx * sf + fz * cf),
                      (x2 + ex * cf - ez * sf, z2 + ex * sf + ez * cf))


def solid_rotations(robot: Robot, q: ArrayLike) -> FloatArray:
    """Orientation of the three solids' link frames in W, array (3, 3, 3)."""
    lf = link_frames(robot, q)
    return np.stack([lf.base_link[:3, :3], lf.front_link[:3, :3], lf.extension_link[:3, :3]])


def inertia_matrix(values: tuple[float, float, float, float, float, float]) -> FloatArray:
    """Symmetric 3×3 tensor from [ixx, ixy, ixz, iyy, iyz, izz] (the YAML order)."""
    ixx, ixy, ixz, iyy, iyz, izz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def pulley_centres_in_base(robot: Robot, theta: float, elongation: float) -> FloatArray:
    """Axles in base_link (x forward, y left, z up), (3, 3); same plane as tension.axle_positions."""
    a = robot.axle_2_3_min + elongation
    return np.array([
        [0.0, 0.0, 0.0],
        [robot.axle_1_2, 0.0, 0.0],
        [robot.axle_1_2 + a * np.cos(theta), 0.0, a * np.sin(theta)],
    ])
