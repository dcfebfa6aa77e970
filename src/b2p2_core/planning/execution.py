"""Executing a planned path: the set-point at any time along a timed list of waypoints.

The planner proves each straight segment between two waypoints inside the feasible set
(joint space), so a follower that moves along those segments, never across them, stays
inside it: :class:`TimedPath` interpolates linearly in joint space between the waypoints,
at the times the planner stamped (the joints' velocity limits respected), and holds the last
waypoint after the end. Times in s from the start of the motion; joints in the robot's units
(rad, m).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class TimedPath:
    """Waypoints ``points`` (one row per waypoint, one column per joint) reached at ``times``
    (s, non-decreasing, the first 0)."""

    times: NDArray[np.float64]
    points: NDArray[np.float64]

    @staticmethod
    def of(times: Sequence[float], points: Sequence[Sequence[float]]) -> TimedPath:
        """Checked: at least one waypoint, finite, times from 0 and never going back."""
        t = np.asarray(times, dtype=float)
        q = np.asarray(points, dtype=float)
        if q.ndim != 2 or q.shape[0] == 0 or t.shape != (q.shape[0],):
            raise ValueError(f"a path needs one time per waypoint, got {t.shape} times for {q.shape} points")
        if not (np.isfinite(t).all() and np.isfinite(q).all()):
            raise ValueError("a path's times and waypoints must be finite")
        if t[0] != 0.0 or (np.diff(t) < 0.0).any():
            raise ValueError("a path's times must start at 0 and never go back")
        return TimedPath(t, q)

    @property
    def duration(self) -> float:
        """s from the first waypoint to the last."""
        return float(self.times[-1])

    def at(self, t: float) -> NDArray[np.float64]:
        """The set-point at ``t`` s: on the segment between the waypoints around ``t`` (the first
        one before 0, the last one after the end)."""
        times, q = self.times, self.points
        if t <= 0.0:
            return q[0].copy()
        if t >= times[-1]:
            return q[-1].copy()
        k = int(np.searchsorted(times, t, side="right")) - 1
        span = times[k + 1] - times[k]
        s = 0.0 if span <= 0.0 else (t - times[k]) / span
        return q[k] + s * (q[k + 1] - q[k])
