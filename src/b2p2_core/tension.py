"""Track-tension geometry of B2P2 (thesis §3.1.1.3, equations 3.1 and 3.2).

Plane of the robot: the chassis frame's x (forward) and z (up) axes, origin on axle 1.
Axle 2 is at (L1, 0); axle 3 at axle 2 + (L2 + l)(cos θ, sin θ), θ > 0 lifting the
front part. The three pulleys have the same radius r, so the convex hull of the pulleys
has perimeter = (perimeter of the triangle of axles) + 2 π r = L1 + (L2 + l) + L + D,
the left side of (3.1). All functions accept numpy arrays and broadcast.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .robot import Robot

FloatArray = NDArray[np.float64]


def axle_positions(robot: Robot, theta: ArrayLike, elongation: ArrayLike) -> FloatArray:
    """Axle centres in the chassis x-z plane, m: array of shape (..., 3, 2)."""
    theta = np.asarray(theta, dtype=float)
    a = robot.axle_2_3_min + np.asarray(elongation, dtype=float)
    theta, a = np.broadcast_arrays(theta, a)
    out = np.zeros(theta.shape + (3, 2))
    out[..., 1, 0] = robot.axle_1_2
    out[..., 2, 0] = robot.axle_1_2 + a * np.cos(theta)
    out[..., 2, 1] = a * np.sin(theta)
    return out


def hull_perimeter(robot: Robot, theta: ArrayLike, elongation: ArrayLike) -> FloatArray:
    """Length of belt the pulleys ask for, m: L1 + (L2 + l) + |axle 3 - axle 1| + D."""
    theta = np.asarray(theta, dtype=float)
    a = robot.axle_2_3_min + np.asarray(elongation, dtype=float)
    l1 = robot.axle_1_2
    # |axle3 - axle1|^2 = L1^2 + a^2 + 2 L1 a cos θ  (law of cosines, angle π - |θ| at axle 2)
    closing = np.sqrt(np.maximum(l1 * l1 + a * a + 2.0 * l1 * a * np.cos(theta), 0.0))
    return l1 + a + closing + robot.wheel_circumference


def elongation_for_length(robot: Robot, theta: ArrayLike, length: ArrayLike) -> FloatArray:
    """l such that the hull perimeter equals ``length`` at angle θ (3.2 generalised), m.

    l = (L1² − K'²) / (2 (L1 cos(π − |θ|) − K')) − L2, K' = length − D − L1. Not clipped
    to the lead-screw travel.
    """
    theta = np.asarray(theta, dtype=float)
    k_prime = np.asarray(length, dtype=float) - robot.wheel_circumference - robot.axle_1_2
    l1 = robot.axle_1_2
    return (l1 * l1 - k_prime * k_prime) / (2.0 * (l1 * np.cos(np.pi - np.abs(theta)) - k_prime)) - robot.axle_2_3_min


def tensioned_elongation(robot: Robot, theta: ArrayLike) -> FloatArray:
    """The tensioned-mode law l = f(θ) (3.2) for the nominal track length K, m."""
    return elongation_for_length(robot, theta, robot.track_nominal_length)


def elongation_band(robot: Robot, theta: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Feasible elongation interval at θ: perimeter in [L_min, L_max] and l in its travel.

    Returns (low, high) in m; where low > high no elongation is feasible at that θ.
    The perimeter increases with l at fixed θ, so the band is the image of the two
    length limits through :func:`elongation_for_length`.
    """
    lo = np.maximum(elongation_for_length(robot, theta, robot.track_min_length), robot.elongation.lower)
    hi = np.minimum(elongation_for_length(robot, theta, robot.track_max_length), robot.elongation.upper)
    return lo, hi


def tensioned_theta_limit(robot: Robot) -> float:
    """Largest |θ| (rad) at which f(θ) stays within the lead-screw travel."""
    # f increases with |θ| on [0, π): solve f(θ) = l_max in closed form.
    a = robot.axle_2_3_min + robot.elongation.upper
    k_prime = robot.track_nominal_length - robot.wheel_circumference - robot.axle_1_2
    l1 = robot.axle_1_2
    cos_int = ((l1 * l1 - k_prime * k_prime) / (2.0 * a) + k_prime) / l1  # cos(π − θ)
    return float(np.pi - np.arccos(np.clip(cos_int, -1.0, 1.0)))
