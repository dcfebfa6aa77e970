"""Heading keeping on a stair from the two lateral range finders (thesis §5.7), ROS-free.

B2P2 keeps itself square to the stair with two SHARP range finders looking sideways from
mid-chassis (robot YAML ``sensors.lateral_left`` / ``lateral_right``) at the walls of the
stairwell, which run perpendicular to the steps. Parallel to the walls is square to the
steps.

:class:`HeadingEstimator` is a two-state Kalman filter over travelled distance, in the frame
of the walls (x along them, y to the left, REP 103):

- state ``y`` (m): lateral position of the lateral sensors' midpoint, 0 where the robot was
  when the filter was reset; ``psi`` (rad, counter-clockwise > 0): the chassis yaw relative
  to the walls, 0 at the reset;
- prediction from the track odometry: ``psi += (dr - dl) / gauge`` (skid steering: the
  turning belts slip, so the process noise grows with the turn asked of them) and
  ``y += ds * sin(psi)`` with ``ds`` the mean belt travel;
- measurement: a sensor at ``(x_s, y_s)`` in base_link looking to ``side`` (+1 left, -1
  right) sees the wall at lateral position ``W`` at ``d = side (W - y - x_s sin psi -
  y_s cos psi) / cos psi``. The walls' positions are states too: learned the first time a
  wall is seen (from the current estimate), refined as the robot moves along it; a wall
  whose readings stop fitting (a door, the end of the wall) is forgotten and learned again.

A reading is used only when finite and within the sensor's valid range; ±inf, NaN and
far readings (no wall in range) give no measurement. Without walls the yaw comes from the
odometry alone and drifts with the belt slip; the chassis roll (a robot skewed on the
nosings rolls) is then the only absolute cue, which :class:`HeadingKeeper` can add.

:class:`HeadingKeeper` turns the estimate into a turn rate (rad/s, cmd_vel angular.z):
``-psi_gain * psi - offset_gain * (y - y_ref)`` plus ``roll_gain * roll``. The first two
terms count only once a wall has been seen: before that the estimate is the belts'
difference alone, and on a stair that is slip, not yaw (a belt held by a riser turns slower
than its twin while the chassis goes straight: in pybullet, 0.2 rad of odometric turn over
the first riser of the default stair for 0.2 deg of chassis yaw), so steering on it would
turn a straight robot askew. Blind, the keeper steers on the roll only. Nothing inside a
``deadband`` (a turning track slips sideways: a correction is asked only when it is worth
it), limited to ``max_turn_rate``. ``y_ref`` is the middle of the two walls once both are
known, else the position at the reset.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class LateralSensor:
    """A lateral range finder: position in base_link (m) and the side it looks to (+1 left, -1 right)."""

    x: float
    y: float
    side: int


def default_sensors() -> tuple[LateralSensor, LateralSensor]:
    """The robot YAML's placement: mid-chassis, one on each side (``sensors.lateral_left/right``)."""
    return LateralSensor(0.16, 0.185, 1), LateralSensor(0.16, -0.185, -1)


def sensors_of(robot_sensors: Mapping[str, Any]) -> tuple[LateralSensor, LateralSensor]:
    """The lateral range finders of a robot YAML's ``sensors`` mapping (``lateral_left`` and
    ``lateral_right``: ``xyz`` in base_link, ``rpy`` whose yaw says where the beam points)."""
    out = []
    for name, default in zip(("lateral_left", "lateral_right"), default_sensors()):
        spec = robot_sensors.get(name) or {}
        xyz = spec.get("xyz", (default.x, default.y, 0.0))
        yaw = float((spec.get("rpy") or (0.0, 0.0, default.side * math.pi / 2))[2])
        out.append(LateralSensor(float(xyz[0]), float(xyz[1]), 1 if math.sin(yaw) > 0 else -1))
    return out[0], out[1]


@dataclass
class HeadingConfig:
    """Parameters of the lateral heading keeping (SI units)."""

    #: the left and right lateral range finders (robot YAML ``sensors.lateral_left/right``)
    sensors: tuple[LateralSensor, LateralSensor] = field(default_factory=default_sensors)
    #: m: distance between the two track centre lines (robot YAML track_gauge)
    gauge: float = 0.31
    #: m: readings beyond this (or +inf) mean no wall in range (GP2Y0A21YK0F: 0.80 m)
    max_range: float = 0.80
    #: m: readings below this are not trusted (the sensor's near limit)
    min_range: float = 0.10
    #: m: standard deviation of a lateral reading (SHARP noise after the driver's median filter)
    range_sigma: float = 0.02
    #: rad: standard deviation of the yaw at the reset (the robot is put roughly square to the stair)
    initial_yaw_sigma: float = math.radians(10.0)
    #: rad^2 of yaw variance added per m of travel (belt slip on the nosings)
    psi_noise_per_m: float = 0.01
    #: share of the odometric turn taken as yaw standard deviation (skid steering slips while turning)
    psi_noise_per_turn: float = 1.0
    #: m^2 of lateral variance added per m of travel
    y_noise_per_m: float = 1e-4
    #: m^2 of wall-position variance added per m of travel (walls not quite straight)
    wall_noise_per_m: float = 1e-5
    #: readings further than this many standard deviations from the prediction are rejected
    gate_sigma: float = 4.0
    #: consecutive rejections of one wall after which it is forgotten (learned again)
    relearn_after: int = 8
    #: (rad/s)/rad: turn rate per rad of estimated yaw
    psi_gain: float = 0.5
    #: (rad/s)/m: turn rate per m of lateral offset from the middle of the walls
    offset_gain: float = 0.5
    #: (rad/s)/rad: turn rate per rad of chassis roll (REP 103: right side up < 0); 0 = off
    roll_gain: float = 2.0
    #: rad/s: corrections smaller than this are not asked (a turning track slips sideways)
    deadband: float = 0.0
    #: rad/s: limit of the heading correction
    max_turn_rate: float = 0.4

    @staticmethod
    def for_robot(robot: Any, **overrides: Any) -> HeadingConfig:
        """The sensors' placement and the track gauge of a :class:`b2p2_core.robot.Robot`."""
        return HeadingConfig(sensors=sensors_of(robot.sensors), gauge=float(robot.track_gauge), **overrides)


_Y, _PSI = 0, 1
_WALL = {1: 2, -1: 3}   # state index of the left and right wall's lateral position


@dataclass
class HeadingEstimator:
    """Extended Kalman filter of [y, psi, W_left, W_right] (m, rad, m, m) over travelled distance.

    The walls' lateral positions are states: learned at first sight with the uncertainty of
    the estimate and of the reading, refined as the robot moves along them.
    """

    config: HeadingConfig = field(default_factory=HeadingConfig)

    def __post_init__(self) -> None:
        self.counters = {"wall_readings": 0, "rejected_readings": 0, "walls_relearned": 0}
        self.reset()

    def reset(self) -> None:
        """Start again: here is y = 0 and psi = 0 (within ``initial_yaw_sigma``), no wall known."""
        self.x = np.zeros(4)
        self.P = np.zeros((4, 4))
        self.P[_PSI, _PSI] = self.config.initial_yaw_sigma ** 2
        self.known = {1: False, -1: False}
        self.rejections = {1: 0, -1: 0}

    @property
    def y(self) -> float:
        return float(self.x[_Y])

    @property
    def psi(self) -> float:
        return float(self.x[_PSI])

    @property
    def walls(self) -> int:
        return int(self.known[1]) + int(self.known[-1])

    def predict(self, ds: float, d_left: float, d_right: float) -> None:
        """Dead reckoning over ``ds`` m of mean belt travel; ``d_left``/``d_right``: each belt's
        travel (m) over the same interval (their difference turns the robot)."""
        cfg = self.config
        if not (math.isfinite(ds) and math.isfinite(d_left) and math.isfinite(d_right)):
            return
        dpsi = (d_right - d_left) / cfg.gauge
        psi_mid = self.x[_PSI] + 0.5 * dpsi
        self.x[_PSI] += dpsi
        self.x[_Y] += ds * math.sin(psi_mid)
        F = np.eye(4)
        F[_Y, _PSI] = ds * math.cos(psi_mid)
        self.P = F @ self.P @ F.T
        self.P[_Y, _Y] += cfg.y_noise_per_m * abs(ds)
        self.P[_PSI, _PSI] += cfg.psi_noise_per_m * abs(ds) + (cfg.psi_noise_per_turn * dpsi) ** 2
        for side, i in _WALL.items():
            if self.known[side]:
                self.P[i, i] += cfg.wall_noise_per_m * abs(ds)

    def _usable(self, d: float) -> bool:
        c = self.config
        return math.isfinite(d) and c.min_range <= d <= c.max_range

    def update(self, left: float, right: float) -> None:
        """One pair of lateral readings (m from each sensor; NaN / +-inf / out of range: no wall)."""
        for sensor, d in zip(self.config.sensors, (left, right)):
            if self._usable(d):
                self._update_sensor(sensor, float(d))

    def _learn_wall(self, s: LateralSensor, d: float) -> None:
        """W = y + x sin(psi) + y_s cos(psi) + side d cos(psi), with its covariance."""
        y, psi = self.x[_Y], self.x[_PSI]
        c, sn = math.cos(psi), math.sin(psi)
        i = _WALL[s.side]
        self.x[i] = y + s.x * sn + s.y * c + s.side * d * c
        G = np.zeros(4)
        G[_Y] = 1.0
        G[_PSI] = s.x * c - s.y * sn - s.side * d * sn
        row = G @ self.P
        self.P[i, :] = row
        self.P[:, i] = row
        self.P[i, i] = float(G @ self.P @ G) + (self.config.range_sigma * c) ** 2
        self.known[s.side] = True
        self.rejections[s.side] = 0

    def _forget_wall(self, side: int) -> None:
        i = _WALL[side]
        self.P[i, :] = 0.0
        self.P[:, i] = 0.0
        self.known[side] = False
        self.counters["walls_relearned"] += 1

    def _update_sensor(self, s: LateralSensor, d: float) -> None:
        cfg = self.config
        if not self.known[s.side]:
            self._learn_wall(s, d)
            return
        i = _WALL[s.side]
        y, psi, wall = self.x[_Y], self.x[_PSI], self.x[i]
        c, sn = math.cos(psi), math.sin(psi)
        n = wall - y - s.x * sn - s.y * c   # lateral distance from the sensor to the wall
        pred = s.side * n / c
        H = np.zeros(4)
        H[_Y] = -s.side / c
        H[i] = s.side / c
        H[_PSI] = s.side * ((-s.x * c + s.y * sn) * c + n * sn) / (c * c)
        S = float(H @ self.P @ H) + cfg.range_sigma ** 2
        innov = d - pred
        if innov * innov > cfg.gate_sigma ** 2 * S:
            self.counters["rejected_readings"] += 1
            self.rejections[s.side] += 1
            if self.rejections[s.side] >= cfg.relearn_after:
                self._forget_wall(s.side)
            return
        self.rejections[s.side] = 0
        self.counters["wall_readings"] += 1
        K = (self.P @ H) / S
        self.x = self.x + K * innov
        self.P = self.P - np.outer(K, H @ self.P)

    def offset(self) -> float:
        """Lateral offset (m) from the middle of the walls when both are known, else from the reset."""
        ref = 0.5 * (self.x[2] + self.x[3]) if self.known[1] and self.known[-1] else 0.0
        return float(self.x[_Y] - ref)


@dataclass
class HeadingKeeper:
    """The estimator and the steering law: odometry and lateral readings in, a turn rate out."""

    config: HeadingConfig = field(default_factory=HeadingConfig)

    def __post_init__(self) -> None:
        self.estimator = HeadingEstimator(self.config)

    def reset(self) -> None:
        self.estimator.reset()

    def step(self, ds: float, d_left: float, d_right: float, lateral_left: float, lateral_right: float,
             roll: float = math.nan) -> float:
        """Predict over the travel, update with the readings, return the turn rate (rad/s)."""
        est = self.estimator
        est.predict(ds, d_left, d_right)
        est.update(lateral_left, lateral_right)
        return self.turn_rate(roll)

    def turn_rate(self, roll: float = math.nan) -> float:
        """``-psi_gain psi - offset_gain offset`` (once a wall is known) ``+ roll_gain roll``, zero
        inside the deadband, limited."""
        cfg, est = self.config, self.estimator
        w = -cfg.psi_gain * est.psi - cfg.offset_gain * est.offset() if est.walls else 0.0
        if cfg.roll_gain and math.isfinite(roll):
            w += cfg.roll_gain * roll
        if abs(w) < cfg.deadband:
            return 0.0
        lim = cfg.max_turn_rate
        return max(-lim, min(lim, w))
