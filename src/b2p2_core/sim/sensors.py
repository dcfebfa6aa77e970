"""Simulated sensors of B2P2, in the sensor board's raw units (no ROS).

- Six SHARP range finders by ray casts against the world (the robot is not hit): the
  four front ones on the stabilised support (robot YAML ``sensors.ir_support``, kept level:
  the beam is horizontal along the robot's heading, servo angle = the chassis inclination
  it compensates, nose-up positive, within ±``servo_limit``), the two lateral ones along
  ±y of base_link. Each beam is ``rays_per_beam`` rays spread over the model's field of
  view; the nearest hit counts. The distance goes through the model's non-linear curve
  (:class:`b2p2_core.sensors.sharp.SharpCurve`), Gaussian output noise is added and the
  result is sent in mV. A SHARP refreshes every ``ir_period`` (≈ 40 ms): frames in between
  repeat the reading with FLAG_IR_STALE, as the board does.
- The chassis 2-axis inclinometer (REP 103 roll/pitch of base_link) and the front-part
  inclinometer (γ, nose-up) from link orientations through the inclinometer models of
  b2p2_core.sensors.inclinometer, with their count noise, rounded and clipped to 11 bits.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..protocols import sensor_board as sb
from ..sensors.inclinometer import RAW_MAX, RAW_MIN, DualAxisInclinometer, SingleAxisInclinometer
from ..sensors.sharp import DEFAULT_FRONT_MODELS, DEFAULT_LATERAL_MODEL, SharpCurve

if TYPE_CHECKING:
    from .engine import Simulation

RAY_GROUP_WORLD = 1   # collision group of world bodies (rays test only this group)
RAY_GROUP_ROBOT = 2


@dataclass
class SensorConfig:
    front_models: Sequence[str] = DEFAULT_FRONT_MODELS
    lateral_models: Sequence[str] = (DEFAULT_LATERAL_MODEL, DEFAULT_LATERAL_MODEL)
    front_vertical_offsets: Sequence[float] = (0.015, 0.005, -0.005, -0.015)  # m on the support
    rays_per_beam: int = 3
    ir_period: float = 0.04       # s between SHARP refreshes
    servo_limit: float = math.radians(90.0)
    noise: bool = True
    seed: int = 0


@dataclass
class SensorSnapshot:
    """One board sample in SI (for tests) and raw units (for the frame)."""

    front_distance: list[float]     # m (inf: nothing within the ray length)
    lateral_distance: list[float]
    ir_front_mv: tuple[int, int, int, int]
    ir_lateral_mv: tuple[int, int]
    chassis_raw: tuple[int, int]
    front_raw: int
    servo_cdeg: int
    flags: int
    roll: float
    pitch: float
    gamma: float


class SimSensors:
    """Samples the sensors of a :class:`~b2p2_core.sim.engine.Simulation`."""

    def __init__(self, sim: Simulation, config: SensorConfig | None = None) -> None:
        self.sim = sim
        self.cfg = config or SensorConfig()
        self.front_curves = [SharpCurve.from_datasheet(m) for m in self.cfg.front_models]
        self.lateral_curves = [SharpCurve.from_datasheet(m) for m in self.cfg.lateral_models]
        self.chassis_incl = DualAxisInclinometer()
        self.front_incl = SingleAxisInclinometer()
        self.rng = random.Random(self.cfg.seed)
        c = sim.client
        for j in [-1] + list(range(c.getNumJoints(sim.body))):
            c.setCollisionFilterGroupMask(sim.body, j, RAY_GROUP_ROBOT, 0xFFFF)
        for b in sim.world_bodies:
            c.setCollisionFilterGroupMask(b, -1, RAY_GROUP_WORLD, 0xFFFF)
        spec = sim.robot.sensors
        self.support = np.array(spec.get("ir_support", {}).get("xyz", (sim.robot.axle_1_2, 0.0, 0.08)), dtype=float)
        self.lateral = [np.array(spec.get(k, {}).get("xyz", (0.16, s * 0.185, 0.03)), dtype=float)
                        for k, s in (("lateral_left", 1), ("lateral_right", -1))]
        self._last_ir_time = -math.inf
        self._last_ir: tuple[list[float], list[float], tuple[int, ...], tuple[int, ...]] | None = None

    # ------------------------------------------------------------------ rays
    def _beams(self, beams: list[tuple[np.ndarray, np.ndarray, np.ndarray, SharpCurve]]) -> list[float]:
        """Nearest hit (m) of each beam (origin, direction, up, curve): one batched ray test."""
        n = max(1, self.cfg.rays_per_beam)
        frm: list[np.ndarray] = []
        to: list[np.ndarray] = []
        lengths: list[float] = []
        for origin, direction, up, curve in beams:
            half = 0.5 * curve.field_of_view
            angles = [0.0] if n == 1 else list(np.linspace(-half, half, n))
            length = 1.5 * curve.max_range + 0.5
            for a in angles:
                frm.append(origin)
                to.append(origin + length * (math.cos(a) * direction + math.sin(a) * up))
                lengths.append(length)
        res = self.sim.client.rayTestBatch([f.tolist() for f in frm], [t.tolist() for t in to],
                                           collisionFilterMask=RAY_GROUP_WORLD)
        d = [r[2] * ln if r[0] >= 0 else math.inf for r, ln in zip(res, lengths)]
        return [min(d[i * n:(i + 1) * n]) for i in range(len(beams))]

    def _mv(self, curve: SharpCurve, distance: float) -> int:
        v = curve.distance_to_voltage(distance)
        if self.cfg.noise:
            v += self.rng.gauss(0.0, curve.noise_voltage)
        return int(min(max(round(1000.0 * v), 0), 0xFFFE))

    # ---------------------------------------------------------------- sample
    def sample(self) -> SensorSnapshot:
        sim = self.sim
        c = sim.client
        pos, orn = sim.link_pose("base_link")
        roll, pitch, yaw = c.getEulerFromQuaternion(orn.tolist())
        _, forn = sim.link_pose("front_link")
        gamma = -c.getEulerFromQuaternion(forn.tolist())[1]
        flags = 0
        if sim.time - self._last_ir_time >= self.cfg.ir_period - 1e-9 or self._last_ir is None:
            self._last_ir_time = sim.time
            rot = np.array(c.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)
            support = pos + rot @ self.support
            heading = np.array([math.cos(yaw), math.sin(yaw), 0.0])
            up = np.array([0.0, 0.0, 1.0])
            beams = [(support + dz * up, heading, up, cv) for dz, cv in zip(self.cfg.front_vertical_offsets, self.front_curves)]
            for k, (off, cv) in enumerate(zip(self.lateral, self.lateral_curves)):
                d = rot @ np.array([0.0, 1.0 if k == 0 else -1.0, 0.0])
                beams.append((pos + rot @ off, d, rot[:, 2], cv))
            dist = self._beams(beams)
            fd, ld = dist[:4], dist[4:]
            fmv = tuple(self._mv(cv, d) for cv, d in zip(self.front_curves, fd))
            lmv = tuple(self._mv(cv, d) for cv, d in zip(self.lateral_curves, ld))
            self._last_ir = (fd, ld, fmv, lmv)
        else:
            flags |= sb.FLAG_IR_STALE
        fd, ld, fmv, lmv = self._last_ir
        rx, ry = self.chassis_incl.angles_to_raw(roll, pitch)
        rg = self.front_incl.gamma_to_raw(gamma)
        if self.cfg.noise:
            rx += self.rng.gauss(0.0, self.chassis_incl.noise_counts)
            ry += self.rng.gauss(0.0, self.chassis_incl.noise_counts)
            rg += self.rng.gauss(0.0, self.front_incl.noise_counts)

        def clip(v: float) -> int:
            return int(min(max(round(v), RAW_MIN), RAW_MAX))

        servo = max(-self.cfg.servo_limit, min(self.cfg.servo_limit, -pitch))  # nose-up inclination compensated
        return SensorSnapshot(list(fd), list(ld), fmv, lmv, (clip(rx), clip(ry)), clip(rg),  # type: ignore[arg-type]
                              int(round(math.degrees(servo) * 100)), flags, roll, pitch, gamma)

    def frame(self, snap: SensorSnapshot | None = None) -> sb.SensorFrame:
        s = snap or self.sample()
        return sb.SensorFrame(ir_front_mv=s.ir_front_mv, ir_lateral_mv=s.ir_lateral_mv, chassis_raw=s.chassis_raw,
                              front_raw=s.front_raw, servo_cdeg=s.servo_cdeg, flags=s.flags)
