"""Differential drive of B2P2's two tracks: Twist (v, ω) → left/right belt speeds.

Skid steering with the track gauge b (distance between the two track centre lines):
v_left = v − ω b / 2, v_right = v + ω b / 2 (m/s, belt speed, forward > 0; ω > 0 turns
left, REP 103). When a belt speed would exceed the maximum, both are scaled by the same
factor, which keeps the curvature ω / v (the path) and slows down along it. An optional
acceleration limit scales both speed changes by one factor too, for the same reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TrackSpeeds:
    """Belt speeds (m/s) and whether saturation shaped them."""

    left: float
    right: float
    saturated: bool = False
    accel_limited: bool = False


def twist_to_tracks(linear_x: float, angular_z: float, gauge: float, max_speed: float) -> TrackSpeeds:
    """Belt speeds from a body twist; non-finite input gives zero speeds (saturated=False).

    linear_x m/s along base_link x, angular_z rad/s about z, gauge m, max_speed m/s (> 0).
    """
    if gauge <= 0.0 or max_speed <= 0.0:
        raise ValueError("gauge and max_speed must be positive")
    if not (math.isfinite(linear_x) and math.isfinite(angular_z)):
        return TrackSpeeds(0.0, 0.0)
    half = 0.5 * gauge * angular_z
    left, right = linear_x - half, linear_x + half
    peak = max(abs(left), abs(right))
    if peak > max_speed:
        k = max_speed / peak
        return TrackSpeeds(left * k, right * k, saturated=True)
    return TrackSpeeds(left, right)


def tracks_to_twist(left: float, right: float, gauge: float) -> tuple[float, float]:
    """Inverse model: (linear_x m/s, angular_z rad/s) from belt speeds."""
    return 0.5 * (left + right), (right - left) / gauge


def limit_acceleration(previous: TrackSpeeds, target: TrackSpeeds, max_accel: float, dt: float) -> TrackSpeeds:
    """Move from ``previous`` towards ``target`` with |Δv| ≤ max_accel·dt on both belts.

    Both changes are scaled by one factor (the larger change hits the limit), so the
    ratio of the changes is kept. max_accel <= 0 or dt <= 0 disables the limit.
    """
    if max_accel <= 0.0 or dt <= 0.0:
        return target
    dl, dr = target.left - previous.left, target.right - previous.right
    peak = max(abs(dl), abs(dr))
    step = max_accel * dt
    if peak <= step:
        return target
    k = step / peak
    return TrackSpeeds(previous.left + k * dl, previous.right + k * dr, target.saturated, accel_limited=True)
