"""Stability of B2P2: centre of gravity, ZMP, support polygon (thesis §3.3, Appendix B).

Everything is expressed in the REP 103 world frame W of :mod:`b2p2_core.kinematics`
(x forward at α = 0, y left, z up, gravity along −z), lengths in m.

* :func:`centre_of_gravity` is (3.24)/(3.25): the mass-weighted mean of the three
  solids' CoGs.
* :func:`zmp` is (3.26)–(3.30) / (B.4)–(B.7), written at a point of the ground plane
  z = h: the point Z where the horizontal moment of gravity + inertia forces vanishes,

      Z_x = (Σ m_i x_i (z̈_i + g) − Σ m_i (z_i − h) ẍ_i − Ḣ_y) / Σ m_i (z̈_i + g)
      Z_y = (Σ m_i y_i (z̈_i + g) − Σ m_i (z_i − h) ÿ_i + Ḣ_x) / Σ m_i (z̈_i + g)

  with Ḣ = Σ (I_i ω̇_i + ω_i × I_i ω_i) the rate of the solids' angular momenta about
  their CoGs (B.3 keeps I ω̇ only; the gyroscopic term is added here, it vanishes in
  planar motion). At rest Z is the CoG's vertical projection. The CoG velocities and
  accelerations come from central differences of the geometric model along the
  second-order Taylor curve q + q̇ h + q̈ h²/2, so only q, q̇, q̈ are needed.
* :func:`support_polygon` / :func:`stability_margin`: convex hull of the contact points
  projected on the ground, and the signed distance of a point to its boundary
  (> 0 inside: the static criterion the thesis keeps after §3.3.3).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import kinematics as kin
from .robot import Robot

FloatArray = NDArray[np.float64]
GRAVITY = 9.80665  # m/s², standard gravity


def _masses(robot: Robot) -> FloatArray:
    return np.array([robot.chassis.mass, robot.front_solid.mass, robot.extension.mass])


def centre_of_gravity(robot: Robot, q: ArrayLike) -> FloatArray:
    """Whole-robot CoG in W (3.24), m."""
    m = _masses(robot)
    return (m[:, None] * kin.solid_cogs(robot, q)).sum(axis=0) / m.sum()


def _vee(w: FloatArray) -> FloatArray:
    """Vector of a (nearly) skew-symmetric matrix, using its skew part."""
    s = 0.5 * (w - w.T)
    return np.array([s[2, 1], s[0, 2], s[1, 0]])


def solid_motion(robot: Robot, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, step: float = 1e-4
                 ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """CoG positions, velocities, accelerations; angular velocities and accelerations (W).

    Returns (G, Ġ, G̈, ω, ω̇), each (3, 3): one row per solid S1, S2, S3.
    """
    q0, v, a = (np.asarray(x, dtype=float).reshape(8) for x in (q, qd, qdd))
    samples = [q0 + v * h + 0.5 * a * h * h for h in (-step, 0.0, step)]
    g = np.stack([kin.solid_cogs(robot, s) for s in samples])
    r = np.stack([kin.solid_rotations(robot, s) for s in samples])
    gd = (g[2] - g[0]) / (2 * step)
    gdd = (g[2] - 2 * g[1] + g[0]) / (step * step)
    rd = (r[2] - r[0]) / (2 * step)
    rdd = (r[2] - 2 * r[1] + r[0]) / (step * step)
    omega = np.empty((3, 3))
    omega_d = np.empty((3, 3))
    for i in range(3):
        omega[i] = _vee(rd[i] @ r[1, i].T)
        omega_d[i] = _vee(rdd[i] @ r[1, i].T + rd[i] @ rd[i].T)
    return g[1], gd, gdd, omega, omega_d


def angular_momentum_rate(robot: Robot, rotations: FloatArray, omega: FloatArray, omega_d: FloatArray
                          ) -> FloatArray:
    """Σ d/dt(I_i ω_i) about each CoG, in W: I ω̇ + ω × I ω with I = R I_link Rᵀ."""
    total = np.zeros(3)
    for i, inert in enumerate((robot.chassis, robot.front_solid, robot.extension)):
        iw = rotations[i] @ kin.inertia_matrix(inert.inertia) @ rotations[i].T
        total += iw @ omega_d[i] + np.cross(omega[i], iw @ omega[i])
    return total


def zmp(robot: Robot, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, ground_height: float = 0.0,
        gravity: float = GRAVITY) -> FloatArray:
    """Zero-moment point (x, y) on the plane z = ground_height, W, m ((3.30), (B.6)–(B.7)).

    Raises ValueError when the vertical ground reaction Σ m (z̈ + g) is not positive
    (the robot is in free fall: no ZMP exists).
    """
    m = _masses(robot)
    g, _, gdd, omega, omega_d = solid_motion(robot, q, qd, qdd)
    hdot = angular_momentum_rate(robot, kin.solid_rotations(robot, q), omega, omega_d)
    fz = m * (gdd[:, 2] + gravity)
    rz = fz.sum()
    if not rz > 1e-9:
        raise ValueError("no ZMP: the vertical ground reaction is not positive (free fall)")
    zx = (np.sum(g[:, 0] * fz) - np.sum(m * (g[:, 2] - ground_height) * gdd[:, 0]) - hdot[1]) / rz
    zy = (np.sum(g[:, 1] * fz) - np.sum(m * (g[:, 2] - ground_height) * gdd[:, 1]) + hdot[0]) / rz
    return np.array([zx, zy])


def zmp_trajectory(robot: Robot, times: ArrayLike, qs: ArrayLike, ground_height: float = 0.0,
                   gravity: float = GRAVITY) -> FloatArray:
    """ZMP along a sampled trajectory q(t_k) (N, 8): q̇, q̈ by numpy.gradient; (N, 2), m."""
    t = np.asarray(times, dtype=float)
    q = np.asarray(qs, dtype=float)
    if q.ndim != 2 or q.shape[1] != 8 or q.shape[0] != t.shape[0] or t.shape[0] < 3:
        raise ValueError("need times (N,) and qs (N, 8) with N >= 3")
    qd = np.gradient(q, t, axis=0, edge_order=2)
    qdd = np.gradient(qd, t, axis=0, edge_order=2)
    return np.stack([zmp(robot, q[k], qd[k], qdd[k], ground_height, gravity) for k in range(len(t))])


def convex_hull_2d(points: ArrayLike) -> FloatArray:
    """Convex hull of 2-D points, counter-clockwise, no repeated or collinear vertices (K, 2).

    Andrew's monotone chain on Python floats: for the few tens of contact points of a
    support polygon this is several times faster than numpy per point (or qhull's set-up)."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float).reshape(-1, 2)})
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-12:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-12:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def support_polygon(contacts: ArrayLike) -> FloatArray:
    """Support polygon: convex hull of the contact points projected on the ground (K, 2)."""
    c = np.asarray(contacts, dtype=float)
    if c.size == 0:
        return np.zeros((0, 2))
    return convex_hull_2d(c.reshape(-1, c.shape[-1])[:, :2])


def _segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Distance of (px, py) to the segment a-b, m (plain floats: called per hull edge at 50 Hz)."""
    ex, ey = bx - ax, by - ay
    den = ex * ex + ey * ey
    t = 0.0 if den == 0.0 else min(max(((px - ax) * ex + (py - ay) * ey) / den, 0.0), 1.0)
    dx, dy = px - (ax + t * ex), py - (ay + t * ey)
    return math.sqrt(dx * dx + dy * dy)


def stability_margin(point: ArrayLike, polygon: ArrayLike) -> float:
    """Signed distance of ``point`` (x, y) to the polygon boundary, m: > 0 inside, < 0 outside.

    A degenerate polygon (a point or a segment) has no inside: the result is minus the
    distance to it (0 on it). An empty polygon gives −inf.
    """
    px, py = (float(v) for v in np.asarray(point, dtype=float)[:2])
    poly = [(float(x), float(y)) for x, y in np.asarray(polygon, dtype=float).reshape(-1, 2)]
    if not poly:
        return float("-inf")
    if len(poly) == 1:
        return -math.hypot(px - poly[0][0], py - poly[0][1])
    if len(poly) == 2:
        return -_segment_distance(px, py, *poly[0], *poly[1])
    d = math.inf
    inside = True
    for (ax, ay), (bx, by) in zip(poly, poly[1:] + poly[:1]):
        if (bx - ax) * (py - ay) - (by - ay) * (px - ax) < 0.0:
            inside = False
        d = min(d, _segment_distance(px, py, ax, ay, bx, by))
    return d if inside else -d


def flat_ground_contacts(robot: Robot, q: ArrayLike, ground_height: float = 0.0, tolerance: float = 1e-3
                         ) -> FloatArray:
    """Contact points of the two tracks with the plane z = ground_height, W, (K, 3).

    A pulley touches when its lowest point is within ``tolerance`` of the plane; each
    touching pulley gives one point under each track centre line (± gauge/2 along the
    chassis's lateral axis). Belt spans between touching pulleys are inside the hull.
    """
    centres = kin.pulley_centres(robot, q)
    lateral = kin.link_frames(robot, q).base_link[:3, 1]
    lateral = lateral - lateral[2] * np.array([0.0, 0.0, 1.0])
    n = np.linalg.norm(lateral)
    lateral = lateral / n if n > 1e-12 else np.array([0.0, 1.0, 0.0])
    out = []
    for c in centres:
        if c[2] - robot.pulley_radius - ground_height <= tolerance:
            for side in (1.0, -1.0):
                p = c + side * 0.5 * robot.track_gauge * lateral
                out.append([p[0], p[1], ground_height])
    return np.array(out).reshape(-1, 3)


def static_stability_margin(robot: Robot, q: ArrayLike, contacts: ArrayLike | None = None,
                            ground_height: float = 0.0) -> float:
    """Signed distance of the CoG projection to the support polygon edge, m (> 0: stable)."""
    pts = flat_ground_contacts(robot, q, ground_height) if contacts is None else np.asarray(contacts, float)
    return stability_margin(centre_of_gravity(robot, q)[:2], support_polygon(pts))
