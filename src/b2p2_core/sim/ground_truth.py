"""Ground truth of the simulation: what no sensor on the robot measures.

Frame odom (x forward, y left, z up, ground z = 0). Pose of base_link; whole-robot CoG
from every link's mass; ZMP from the CoG acceleration (point-mass form of thesis
3.26-3.30: x_zmp = x_g - (z_g - z_s) ẍ_g / (z̈_g + g), on the plane z_s of the lowest
contact); contacts with the world; the static stability margin (signed distance of the
CoG's vertical projection to the edge of the support polygon, the convex hull of the
contacts in the horizontal plane, > 0 inside, the criterion the thesis keeps, §3.3.3);
steps climbed and descended (the tread axle 1, the rearmost axle, is on: climbed above the
one it started on, descended below the highest one it has been on, so a climb then a
descent counts both);
tipped over (the chassis up axis more than ``tip_angle`` from the vertical, latched).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..stability import stability_margin, support_polygon

if TYPE_CHECKING:
    from .engine import Simulation

TIP_ANGLE = math.radians(75.0)


@dataclass(frozen=True)
class GroundTruth:
    time: float
    position: tuple[float, float, float]              # base_link in odom, m
    orientation: tuple[float, float, float, float]    # xyzw
    linear_velocity: tuple[float, float, float]       # base_link, expressed in base_link, m/s
    angular_velocity: tuple[float, float, float]      # rad/s, base_link axes
    roll: float
    pitch: float                                      # REP 103 (nose down > 0)
    yaw: float
    cog: tuple[float, float, float]
    zmp: tuple[float, float, float]
    contacts: tuple[tuple[float, float, float], ...]
    stability_margin: float                           # m
    perimeter: float                                  # m
    tipped_over: bool
    steps_climbed: int                                # treads axle 1 reached above its start tread
    max_inclination: float                            # rad, largest |pitch| seen
    distance: float                                   # m travelled by base_link (path length)
    steps_descended: int = 0                          # treads axle 1 reached below the highest it was on

    @property
    def inclination(self) -> float:
        """Chassis inclination β, nose up > 0 (= -pitch)."""
        return -self.pitch


class GroundTruthEstimator:
    """Keeps the history ground truth needs (CoG acceleration, latches, path length)."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        c = sim.client
        self.links = [-1] + list(range(c.getNumJoints(sim.body)))
        self.masses = np.array([c.getDynamicsInfo(sim.body, j)[0] for j in self.links])
        self.total_mass = float(self.masses.sum())
        self.tipped = False
        self.steps_climbed = 0
        self.steps_descended = 0
        self._start_tread: int | None = None  # the tread axle 1 was on at the first sample
        self._top_tread = 0  # the highest tread axle 1 has been on
        self.max_incl = 0.0
        self.distance = 0.0
        self._last_pos: np.ndarray | None = None
        self._cog_hist: list[tuple[float, np.ndarray]] = []
        self._every = max(1, int(round(0.01 / sim.params.time_step)))  # CoG sampled at ~100 Hz
        self._nosings = sim.world.nosings()
        self._cos_tip = math.cos(TIP_ANGLE)

    def cog(self) -> np.ndarray:
        c, b = self.sim.client, self.sim.body
        pos = [c.getBasePositionAndOrientation(b)[0]]
        pos += [s[0] for s in c.getLinkStates(b, self.links[1:])]
        return (self.masses[:, None] * np.array(pos)).sum(axis=0) / self.total_mass

    def after_step(self) -> None:
        sim = self.sim
        if sim.steps % self._every:
            return
        c = sim.client
        pos, _ = c.getBasePositionAndOrientation(sim.body)
        # the base_link frame, not pybullet's base (the principal axes of its inertia, pitched
        # 8 deg from base_link by the inertia's ixz): tip-over and inclination are base_link's
        _, orn = sim.link_pose("base_link")
        orn = orn.tolist()
        m = c.getMatrixFromQuaternion(orn)
        up_z = m[8]
        if up_z < self._cos_tip:
            self.tipped = True
        pitch = c.getEulerFromQuaternion(orn)[1]
        self.max_incl = max(self.max_incl, abs(pitch))
        p = np.array(pos)
        if self._last_pos is not None:
            self.distance += float(np.linalg.norm(p - self._last_pos))
        self._last_pos = p
        self._cog_hist.append((sim.time, self.cog()))
        if len(self._cog_hist) > 5:
            self._cog_hist.pop(0)
        if len(self._nosings):
            axle1, _ = sim.link_pose("base_link")
            r = sim.robot.pulley_radius
            # the tread axle 1 is on: the nosings behind it (stair x) and below it
            k = int(np.sum((self._nosings[:, 0] < axle1[0]) & (self._nosings[:, 1] < axle1[2] - 0.5 * r)))
            if self._start_tread is None:
                self._start_tread = self._top_tread = k
            self._top_tread = max(self._top_tread, k)
            self.steps_climbed = max(self.steps_climbed, k - self._start_tread)
            self.steps_descended = max(self.steps_descended, self._top_tread - k)

    def compute(self) -> GroundTruth:
        sim = self.sim
        c = sim.client
        pos, orn = sim.link_pose("base_link")
        lin, ang = c.getBaseVelocity(sim.body)
        rot = np.array(c.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)
        roll, pitch, yaw = c.getEulerFromQuaternion(orn.tolist())
        cog = self.cog()
        # One query for every contact of the robot; keep those with the world (position on B).
        contacts = [cp[6] for cp in c.getContactPoints(bodyA=sim.body) if cp[2] != sim.body]
        cts = np.array(contacts) if contacts else np.zeros((0, 3))
        z_s = float(cts[:, 2].min()) if len(cts) else 0.0
        zmp = np.array([cog[0], cog[1], z_s])
        h = self._cog_hist
        if len(h) >= 3:
            (t0, a), (_, b_), (t2, cc) = h[-3], h[-2], h[-1]
            dt = 0.5 * (t2 - t0)
            if dt > 0:
                acc = (cc - 2 * b_ + a) / (dt * dt)
                den = acc[2] + sim.params.gravity
                if den > 1e-3:
                    zmp[0] = cog[0] - (cog[2] - z_s) * acc[0] / den
                    zmp[1] = cog[1] - (cog[2] - z_s) * acc[1] / den
        # contacts a micrometre apart are one (pybullet reports a contact per manifold point)
        margin = stability_margin(cog[:2], support_polygon(np.round(cts, 6))) if len(cts) else -math.inf
        return GroundTruth(
            time=sim.time,
            position=tuple(float(v) for v in pos),  # type: ignore[arg-type]
            orientation=tuple(float(v) for v in orn),  # type: ignore[arg-type]
            linear_velocity=tuple(float(v) for v in rot.T @ np.array(lin)),  # type: ignore[arg-type]
            angular_velocity=tuple(float(v) for v in rot.T @ np.array(ang)),  # type: ignore[arg-type]
            roll=float(roll), pitch=float(pitch), yaw=float(yaw),
            cog=tuple(float(v) for v in cog),  # type: ignore[arg-type]
            zmp=tuple(float(v) for v in zmp),  # type: ignore[arg-type]
            contacts=tuple(tuple(float(v) for v in p) for p in cts),  # type: ignore[misc]
            stability_margin=float(margin),
            perimeter=float(sim.tension.perimeter),
            tipped_over=self.tipped,
            steps_climbed=self.steps_climbed,
            max_inclination=self.max_incl,
            distance=self.distance,
            steps_descended=self.steps_descended,
        )
