"""Turning around in place on a landing (skid steering), ROS-free.

Between a climb and the descent of the same stair the robot turns half a turn on the top
landing: the front part must lead going down (the descent posture reaches down each riser
ahead of the CoG), and reversing down would put the tracks' rear end, with nothing to catch
the robot, over each nosing first. The tracks turn in opposite directions; the yaw comes from
the track odometry, ``(right - left) / track_gauge``, times ``odometry_ratio``: a skid-steered
track slips sideways as it turns, so the chassis turns less than the belts say (measured in
pybullet: 158 deg of yaw for 174 deg of belt odometry with the front part in line, 0.91). The
rate ramps down over the last ``slow_angle`` so that the turn ends where it should; the
descent's heading keeping (lateral range finders, roll) squares the rest as the robot drives.

Safety: the turn stops (FAULT) when the chassis inclination or roll goes beyond
``max_tilt`` (a track over the landing's edge), when the odometry goes stale, or after
``timeout`` s; the robot is then stopped where it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TurnConfig:
    """How the robot turns in place (rad, rad/s, s)."""

    angle: float = math.pi           # rad of yaw, counter-clockwise > 0 (REP 103)
    rate: float = 0.5                # rad/s of chassis yaw rate while turning
    min_rate: float = 0.25           # rad/s at the end of the ramp-down (slower, the belts stick)
    slow_angle: float = math.radians(20.0)  # rad before the end over which the rate ramps down
    odometry_ratio: float = 0.91     # chassis yaw / belt-odometry yaw (skid steering)
    max_tilt: float = math.radians(12.0)  # rad of |inclination| or |roll| that stops the turn
    sensor_timeout: float = 0.5      # s: an odometry or inclinometer sample older than this stops the turn
    timeout: float = 30.0            # s for the whole turn


@dataclass
class TurnOutput:
    """One tick of the turn: a cmd_vel (m/s, rad/s) and where the turn is."""

    linear: float
    angular: float
    turning: bool
    done: bool
    fault: bool
    reason: str
    yaw: float  # rad turned so far (odometry x odometry_ratio)


class TurnAround:
    """Half a turn (``config.angle``) in place from the track odometry (m of belt travel per side)."""

    def __init__(self, track_gauge: float, config: TurnConfig | None = None) -> None:
        if not track_gauge > 0.0:
            raise ValueError(f"track_gauge must be > 0 m, got {track_gauge!r}")
        self.gauge = float(track_gauge)
        self.config = config or TurnConfig()
        self.turning = False
        self.reason = "idle"
        self._start: tuple[float, float] | None = None
        self._started_at = math.nan
        self._tracks: tuple[float, float, float] | None = None  # (left m, right m, stamp s)
        self._tilt: tuple[float, float, float] | None = None    # (inclination rad, roll rad, stamp s)
        self.yaw = 0.0

    def on_tracks(self, left: float, right: float, stamp: float) -> None:
        if math.isfinite(left) and math.isfinite(right):
            self._tracks = (float(left), float(right), float(stamp))

    def on_chassis(self, inclination: float, roll: float, stamp: float) -> None:
        if math.isfinite(inclination) and math.isfinite(roll):
            self._tilt = (float(inclination), float(roll), float(stamp))

    def start(self, now: float) -> tuple[bool, str]:
        """Begin the turn; refused (False, why) without fresh odometry and inclinometer, or tilted."""
        why = self._stale(now)
        if why:
            return False, f"refused: {why}"
        assert self._tilt is not None
        if max(abs(self._tilt[0]), abs(self._tilt[1])) > self.config.max_tilt:
            return False, (f"refused: tilted (inclination {math.degrees(self._tilt[0]):.1f} deg, roll "
                           f"{math.degrees(self._tilt[1]):.1f} deg; at most {math.degrees(self.config.max_tilt):.0f})")
        assert self._tracks is not None
        self._start = self._tracks[:2]
        self._started_at = now
        self.yaw = 0.0
        self.turning = True
        self.reason = f"turning {math.degrees(self.config.angle):.0f} deg in place"
        return True, self.reason

    def cancel(self, why: str) -> None:
        if self.turning:
            self.turning = False
            self.reason = f"turn cancelled: {why}"

    def _stale(self, now: float) -> str:
        t = self.config.sensor_timeout
        if self._tracks is None or now - self._tracks[2] > t:
            return "stale track odometry"
        if self._tilt is None or now - self._tilt[2] > t:
            return "stale chassis inclinometer"
        return ""

    def step(self, now: float) -> TurnOutput:
        """The cmd_vel of this tick; the turn ends done (the angle reached) or in a fault."""
        cfg = self.config
        if not self.turning:
            return TurnOutput(0.0, 0.0, False, False, False, self.reason, self.yaw)
        assert self._start is not None
        why = self._stale(now)
        if not why and self._tilt is not None:
            incl, roll, _ = self._tilt
            if max(abs(incl), abs(roll)) > cfg.max_tilt:
                why = (f"tilting while turning: inclination {math.degrees(incl):.1f} deg, roll "
                       f"{math.degrees(roll):.1f} deg beyond {math.degrees(cfg.max_tilt):.0f} deg")
        if not why and now - self._started_at > cfg.timeout:
            why = f"not turned in {cfg.timeout:.0f} s ({math.degrees(self.yaw):.0f} deg)"
        if self._tracks is not None:
            dl = self._tracks[0] - self._start[0]
            dr = self._tracks[1] - self._start[1]
            self.yaw = (dr - dl) / self.gauge * cfg.odometry_ratio
        if why:
            self.turning = False
            self.reason = f"turn stopped: {why}"
            return TurnOutput(0.0, 0.0, False, False, True, self.reason, self.yaw)
        left = abs(cfg.angle) - math.copysign(1.0, cfg.angle) * self.yaw
        if left <= 0.0:
            self.turning = False
            self.reason = (f"turned around: {math.degrees(self.yaw):.0f} deg by the track odometry in "
                           f"{now - self._started_at:.1f} s")
            return TurnOutput(0.0, 0.0, False, True, False, self.reason, self.yaw)
        rate = max(min(cfg.min_rate, cfg.rate), min(cfg.rate, cfg.rate * left / cfg.slow_angle))
        return TurnOutput(0.0, math.copysign(rate, cfg.angle), True, False, False, self.reason, self.yaw)
