"""Track-tension geometry of B2P2 (thesis §3.1.1.3, equations 3.1 and 3.2).

Plane of the robot: the chassis frame's x (forward) and z (up) axes, origin on axle 1.
Axle 2 is at (L1, 0); axle 3 at axle 2 + (L2 + l)(cos θ, sin θ), θ > 0 lifting the
front part. The three pulleys have the same radius r, so the convex hull of the pulleys
has perimeter = (perimeter of the triangle of axles) + 2 π r = L1 + (L2 + l) + L + D,
the left side of (3.1). All functions accept numpy arrays and broadcast.
"""

from __future__ import annotations

import math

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


# --- Bounds over a box of postures (used by the servo's guarantee) -------------------
#
# For |θ| < π and a = L2 + l > 0 the perimeter P(θ, l) = L1 + a + c + D, with
# c = sqrt(L1² + a² + 2 L1 a cos θ), is
#   * strictly increasing in l: ∂P/∂a = 1 + (a + L1 cos θ)/c > 0, because
#     c² = (a + L1 cos θ)² + (L1 sin θ)² ≥ (a + L1 cos θ)² (equality only at θ = 0 or π,
#     where a + L1 cos θ > 0 for θ = 0);
#   * decreasing in |θ|: ∂P/∂θ = −L1 a sin θ / c has the sign of −θ.
# Hence over any box [θa, θb] × [la, lb] the extremes are at known corners:
#   max P = P(θ_near, lb), θ_near the point of [θa, θb] closest to 0,
#   min P = P(θ_far, la),  θ_far the end of [θa, θb] farthest from 0.
# Any motion whose θ and l stay within such a box (e.g. each joint moving monotonically
# between two samples, in any order and at any speed) has its perimeter within these
# bounds: this is what lets the servo guarantee the perimeter between samples.


def theta_near_far(theta_lo: float, theta_hi: float) -> tuple[float, float]:
    """(θ closest to 0, θ farthest from 0) over the interval [theta_lo, theta_hi], rad."""
    if theta_lo > theta_hi:
        theta_lo, theta_hi = theta_hi, theta_lo
    near = 0.0 if theta_lo <= 0.0 <= theta_hi else (theta_lo if theta_lo > 0.0 else theta_hi)
    far = theta_lo if abs(theta_lo) >= abs(theta_hi) else theta_hi
    return near, far


def perimeter_box_bounds(robot: Robot, theta_lo: float, theta_hi: float, l_lo: float, l_hi: float
                         ) -> tuple[float, float]:
    """Exact (min, max) hull perimeter over the box [θ_lo, θ_hi] × [l_lo, l_hi], m (|θ| < π)."""
    near, far = theta_near_far(theta_lo, theta_hi)
    lo, hi = min(l_lo, l_hi), max(l_lo, l_hi)
    return perimeter_scalar(robot, far, lo), perimeter_scalar(robot, near, hi)


def box_elongation_band(robot: Robot, theta_lo: float, theta_hi: float, length_min: float | None = None,
                        length_max: float | None = None) -> tuple[float, float]:
    """Elongations l such that every posture of [θ_lo, θ_hi] × {l} has P in [length_min, length_max].

    Then any box [θ_lo, θ_hi] × [la, lb] with [la, lb] inside the returned interval is
    feasible (see the monotonicity argument above). Also clipped to the lead-screw
    travel. Defaults: the robot's L_min and L_max. Returns (low, high); empty if low > high.
    """
    near, far = theta_near_far(theta_lo, theta_hi)
    lmin = robot.track_min_length if length_min is None else length_min
    lmax = robot.track_max_length if length_max is None else length_max
    lo = max(elongation_for_length_scalar(robot, far, lmin), robot.elongation.lower)
    hi = min(elongation_for_length_scalar(robot, near, lmax), robot.elongation.upper)
    return lo, hi


def perimeter_scalar(robot: Robot, theta: float, elongation: float) -> float:
    """:func:`hull_perimeter` for one posture, with the math module (fast in loops), m."""
    a = robot.axle_2_3_min + elongation
    l1 = robot.axle_1_2
    return l1 + a + math.sqrt(max(l1 * l1 + a * a + 2.0 * l1 * a * math.cos(theta), 0.0)) + robot.wheel_circumference


def elongation_for_length_scalar(robot: Robot, theta: float, length: float) -> float:
    """:func:`elongation_for_length` for one θ, with the math module, m."""
    k_prime = length - robot.wheel_circumference - robot.axle_1_2
    l1 = robot.axle_1_2
    return (k_prime * k_prime - l1 * l1) / (2.0 * (k_prime + l1 * math.cos(theta))) - robot.axle_2_3_min


def tensioned_elongation_scalar(robot: Robot, theta: float) -> float:
    """f(θ) (3.2) for one θ, with the math module, m."""
    return elongation_for_length_scalar(robot, theta, robot.track_nominal_length)


def relaxed_elongation(robot: Robot, theta: ArrayLike, slack: float) -> FloatArray:
    """l for a hull perimeter of K - ``slack`` at angle θ (relaxed mode: the belt that much
    short of taut), kept in the elongation band and the lead screw's travel, m."""
    lo, hi = elongation_band(robot, theta)
    le = elongation_for_length(robot, theta, robot.track_nominal_length - slack)
    return np.clip(np.clip(le, lo, np.maximum(lo, hi)), robot.elongation.lower, robot.elongation.upper)


def belly_sag(span: ArrayLike, slack: ArrayLike, s: ArrayLike | None = None) -> FloatArray:
    """How far a slack belt span can be pushed in, m: the belt between two tangent points
    ``span`` m apart takes the whole ``slack`` (m), so a point pressing it lies on the ellipse
    whose foci are the tangent points (major axis span + slack); its depth at ``s`` m from the
    first tangent point (None: mid-span, the deepest)."""
    span = np.asarray(span, dtype=float)
    half = 0.5 * span
    a = half + 0.5 * np.maximum(np.asarray(slack, dtype=float), 0.0)
    x = 0.0 if s is None else np.asarray(s, dtype=float) - half
    return np.sqrt((a * a - half * half) * np.maximum(1.0 - x * x / (a * a), 0.0))


def belly_hug_depth(span: float, slack: ArrayLike, s: ArrayLike, max_depth: float, taper: float) -> FloatArray:
    """How deep a nosing at ``s`` m from the belly's rear tangent point sits inside the slack
    belly span (axles 1-2, ``span`` m), m (thesis §3.1.2.1: in relaxed mode the chassis hugs
    the obstacle). The slack's :func:`belly_sag`, capped by ``max_depth`` and tapering
    linearly to 0 over ``taper`` m toward each pulley, where the belt wraps the pulley.
    The hug model of both simulators (quasi-static and pybullet)."""
    s = np.asarray(s, dtype=float)
    ell = belly_sag(span, slack, s)
    tap = max_depth * np.clip(np.minimum(s, span - s) / taper, 0.0, 1.0)
    return np.minimum(np.minimum(ell, tap), max_depth)
