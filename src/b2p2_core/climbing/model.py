"""B2P2's planar geometric model for the quasi-static stair simulator (thesis §3.2, §5.5.2).

Plane of travel: world x forward (up the stair), z up, metres. A pose is the rear axle
(axle 1) position ``(x1, z1)`` and the chassis inclination ``beta`` (rad, nose-up > 0,
thesis chapter 5 convention, the NEGATIVE of the REP 103 pitch). The front part is at
``theta`` (rad, > 0 lifts it) and the lead screw at ``l`` (m). Axles:

    A1 = (x1, z1)
    A2 = A1 + L1 (cos beta, sin beta)
    A3 = A2 + (L2 + l) (cos(beta + theta), sin(beta + theta))

The track hull is the convex hull of the three pulley circles (radius r): the axle
triangle widened by r. Everything here broadcasts over leading array dimensions so that
one call handles a whole population and many candidate poses.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from .. import kinematics, tension
from ..robot import Robot, load_robot

FloatArray = NDArray[np.float64]

try:  # the ufunc behind np.clip, without its Python wrapper (same results)
    _clip = np._core.umath.clip
except AttributeError:  # pragma: no cover - older numpy
    _clip = np.clip


@dataclass(frozen=True)
class Calibration:
    """Named model parameters that the thesis does not give and that were calibrated.

    See b2p2_control/doc/stair_climbing.md ("Calibration") for how each value was chosen
    against the thesis's own capabilities (10 x 0.20 x 0.25 climbed, 0.35 m step).
    """

    #: Steepest track tangent (rad above horizontal) along which the belt can haul the
    #: robot at a contact; None (default): the robot YAML's ``model_calibration.max_climb_angle``.
    #: A rubber track with grousers hooks stair nosings: the thesis grid (Fig. 5.21) has
    #: 59 deg stairs (0.25 rise x 0.15 run) that B2P2 climbed, so the value must exceed 59 deg.
    max_climb_angle: float | None = None
    #: Offset added to the chassis (S1) CoG of the robot YAML, (dx, dz) in the chassis
    #: frame, m; None (default): the robot YAML's ``model_calibration.chassis_cog_offset``
    #: (its x and z), the one calibration both simulators share (+0.10, -0.03). With the
    #: plain B.3 reading (CoG 3.5 cm above the axle line, mid-chassis; offset (0, 0)) no
    #: policy crosses a 0.15 m riser from the floor here: the CoG never gets ahead of the
    #: first nosing while the rear pulley is down (as in pybullet); see the doc ("Calibration").
    chassis_cog_offset: tuple[float, float] | None = None
    #: Track slack the climber keeps in relaxed mode: l is set so that the hull
    #: perimeter is K - slack (then clipped to the lead-screw travel), m.
    relaxed_slack: float = 0.01
    #: Deepest a nosing may press into the slack belly span (axles 1-2), m (thesis §3.1.2.1:
    #: in relaxed mode "the chassis hugs the obstacle ... and lowers the CoG"); 0: a rigid
    #: belly; None (default): the robot YAML's ``model_calibration.belly_hug_depth``. See
    #: :func:`hug_depth`.
    hug_max_depth: float | None = None
    #: Length over which that depth tapers to 0 toward each pulley of the span, m; None: the
    #: robot YAML's ``model_calibration.belly_hug_taper``.
    hug_taper: float | None = None

    def resolved(self, robot: Robot) -> Calibration:
        """This calibration with every None taken from the robot YAML's ``model_calibration``."""
        off = self.chassis_cog_offset
        if off is None:
            off = (robot.chassis_cog_calibration[0], robot.chassis_cog_calibration[2])
        return replace(self, chassis_cog_offset=off, max_climb_angle=_given(self.max_climb_angle, robot.max_climb_angle),
                       hug_max_depth=_given(self.hug_max_depth, robot.belly_hug_depth),
                       hug_taper=_given(self.hug_taper, robot.belly_hug_taper))


def _given(value: float | None, default: float) -> float:
    return default if value is None else value


@dataclass(frozen=True)
class PlanarRobot:
    """The numbers of B2P2 the planar model needs (from the robot YAML)."""

    r: float  # pulley radius, m
    l1: float  # axle 1 - axle 2, m
    l2: float  # minimum axle 2 - axle 3, m
    l_min: float
    l_max: float
    theta_min: float
    theta_max: float
    theta_rate: float  # rad/s
    l_rate: float  # m/s
    m_chassis: float
    m_front: float
    m_ext: float
    cog_chassis: tuple[float, float]  # chassis frame (x, z), m
    cog_front: tuple[float, float]  # front-part frame at axle 2 (along, normal), m
    cog_ext: tuple[float, float]  # extension frame at axle 2 + l (along, normal), m
    ir_mount: tuple[float, float]  # IR support in the chassis frame (x, z), m
    robot: Robot = field(compare=False, repr=False)
    calibration: Calibration = field(default_factory=Calibration)

    @property
    def mass(self) -> float:
        return self.m_chassis + self.m_front + self.m_ext

    @classmethod
    def from_robot(cls, robot: Robot | None = None, calibration: Calibration | None = None) -> PlanarRobot:
        robot = robot or load_robot()
        cal = (calibration or Calibration()).resolved(robot)
        cc = robot.chassis.cog
        off = cal.chassis_cog_offset
        assert off is not None
        ir = robot.sensors.get("ir_support", {}).get("xyz", [robot.axle_1_2, 0.0, 0.08])
        return cls(
            r=robot.pulley_radius,
            l1=robot.axle_1_2,
            l2=robot.axle_2_3_min,
            l_min=robot.elongation.lower,
            l_max=robot.elongation.upper,
            theta_min=robot.front.lower,
            theta_max=robot.front.upper,
            theta_rate=robot.front.velocity,
            l_rate=robot.elongation.velocity,
            m_chassis=robot.chassis.mass,
            m_front=robot.front_solid.mass,
            m_ext=robot.extension.mass,
            # The URDF link frames are x forward, z up: (x, z) is the planar CoG.
            cog_chassis=(cc[0] + off[0], cc[2] + off[1]),
            cog_front=(robot.front_solid.cog[0], robot.front_solid.cog[2]),
            cog_ext=(robot.extension.cog[0], robot.extension.cog[2]),
            ir_mount=(float(ir[0]), float(ir[2])),
            robot=robot,
            calibration=cal,
        )

    def relaxed_elongation(self, theta: FloatArray | float) -> FloatArray:
        """l the climber commands in relaxed mode at angle theta: perimeter K - slack, m."""
        return tension.relaxed_elongation(self.robot, theta, self.calibration.relaxed_slack)


def axles(m: PlanarRobot, x1: FloatArray, z1: FloatArray, beta: FloatArray,
          theta: FloatArray, l: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Axle centres: (xs, zs), each of shape (..., 3)."""
    cb, sb = np.cos(beta), np.sin(beta)
    a = m.l2 + l
    cf, sf = np.cos(beta + theta), np.sin(beta + theta)
    x2 = x1 + m.l1 * cb
    z2 = z1 + m.l1 * sb
    x3 = x2 + a * cf
    z3 = z2 + a * sf
    shape = np.broadcast_shapes(np.shape(x1), np.shape(z1), np.shape(x3), np.shape(z3))
    xs = np.empty(shape + (3,))
    zs = np.empty(shape + (3,))
    xs[..., 0], xs[..., 1], xs[..., 2] = x1, x2, x3
    zs[..., 0], zs[..., 1], zs[..., 2] = z1, z2, z3
    return xs, zs


def flat_inclination(m: PlanarRobot, theta: FloatArray | float, l: FloatArray | float) -> FloatArray:
    """Chassis inclination (rad, nose up > 0) of the robot at rest on flat ground with the
    front part at ``theta`` (rad) and elongation ``l`` (m): 0 with the front part raised or in
    line (the robot on pulleys 1 and 2); lowered (theta < 0), the front pulley props the
    chassis up: axles 1 and 3 at the same height, tan beta = -a sin(theta) / (l1 + a cos(theta)),
    a = l2 + l."""
    th = np.minimum(np.asarray(theta, dtype=float), 0.0)
    a = m.l2 + np.asarray(l, dtype=float)
    return np.arctan2(-a * np.sin(th), m.l1 + a * np.cos(th))


def centre_of_gravity(m: PlanarRobot, x1: FloatArray, z1: FloatArray, beta: FloatArray,
                      theta: FloatArray, l: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Whole-robot CoG in the world plane, m (the static criterion of §3.3 uses its x)."""
    _, _, gx, gz = axles_and_cog(m, x1, z1, beta, theta, l)
    return gx, gz


def axles_and_cog(m: PlanarRobot, x1: FloatArray, z1: FloatArray, beta: FloatArray, theta: FloatArray,
                  l: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`axles` and :func:`centre_of_gravity` of the same poses, sharing the trigonometry.

    Same float operations as the two functions (bit-identical results): (xs, zs, gx, gz).
    The CoGs are :func:`b2p2_core.kinematics.planar_pose`'s, with the model's (calibrated) ones.
    """
    p = kinematics.planar_pose(x1, z1, beta, theta, l, m.l1, m.cog_chassis, m.cog_front, m.cog_ext)
    a = m.l2 + l
    x3 = p.x2 + a * p.cf
    z3 = p.z2 + a * p.sf
    shape = x3.shape if x3.shape == z3.shape else np.broadcast_shapes(x3.shape, z3.shape)
    xs = np.empty(shape + (3,))
    zs = np.empty(shape + (3,))
    xs[..., 0], xs[..., 1], xs[..., 2] = x1, p.x2, x3
    zs[..., 0], zs[..., 1], zs[..., 2] = z1, p.z2, z3
    (x_c, z_c), (x_f, z_f), (x_e, z_e) = p.chassis, p.front, p.extension
    mt = m.mass
    return (xs, zs, (m.m_chassis * x_c + m.m_front * x_f + m.m_ext * x_e) / mt,
            (m.m_chassis * z_c + m.m_front * z_f + m.m_ext * z_e) / mt)


def track_slack(m: PlanarRobot, theta: FloatArray, l: FloatArray) -> FloatArray:
    """Belt length the hull does not use (K - hull perimeter, >= 0) at posture (theta, l), m."""
    return np.maximum(m.robot.track_nominal_length - tension.hull_perimeter(m.robot, theta, l), 0.0)


def hug_depth(m: PlanarRobot, s1: FloatArray, slack: FloatArray) -> FloatArray:
    """How deep a nosing at chord abscissa ``s1`` (m from the belly's rear tangent point) sits
    inside the slack belly span, m.

    The belt T1-N-T2, of length L1 + slack, puts N on the ellipse of foci T1, T2; the depth is
    capped by ``Calibration.hug_max_depth`` and tapers linearly to 0 over
    ``Calibration.hug_taper`` toward each pulley (where the belt wraps the pulley).
    """
    cal = m.calibration
    return tension.belly_hug_depth(m.l1, slack, s1, cal.hug_max_depth, cal.hug_taper)


def ir_sensor_position(m: PlanarRobot, x1: FloatArray, z1: FloatArray, beta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """World position of the stabilised IR support (chassis mount of the robot YAML)."""
    cb, sb = np.cos(beta), np.sin(beta)
    mx, mz = m.ir_mount
    return x1 + mx * cb - mz * sb, z1 + mx * sb + mz * cb


#: Piece indices of :func:`envelope_pieces`: 0-2 the pulley circles, 3-5 the edges
#: (A1-A2, A2-A3, A3-A1), 6 none (outside the hull's horizontal extent).
NO_PIECE = 6
_NEXT = np.array([1, 2, 0])  # edge i runs from axle i to axle _NEXT[i]


_INF_BITS = int(np.array(np.inf).view(np.int64))
_NEG_INF_BITS = int(np.array(-np.inf).view(np.int64))
#: above this many elements a masked fill is done arithmetically (numpy's masked
#: assignment / where are slow on large random masks), below it by assignment
_BIG = 2048


def mask_to(t: FloatArray, mask: NDArray[np.bool_], value: float = np.inf) -> FloatArray:
    """``t[mask] = value`` (+-inf) in place, and returns ``t``.

    Large arrays: ``t += bits`` where bits is +0.0 or +-inf; x + 0.0 == x for every
    float but -0.0, and the values masked here are never -0.0 (an IEEE difference or
    sum of finite values is -0.0 only from -0.0 operands), so the result is the same.
    """
    if t.size <= _BIG:
        t[mask] = value
        return t
    bits = _INF_BITS if value > 0 else _NEG_INF_BITS
    pen = np.multiply(mask, bits, dtype=np.int64)
    return np.add(t, pen.view(np.float64), out=t)


def _piece_first(a: FloatArray) -> FloatArray:
    """View of (..., 3) as (3, ...)."""
    return a.transpose((a.ndim - 1,) + tuple(range(a.ndim - 1)))


def _edge_terms(xs: FloatArray, zs: FloatArray, r: float):
    """Per-pose constants of the three offset edges A1-A2, A2-A3, A3-A1, edge index first.

    Returns ((ax, az, bz - az, denom, lo, hi, non-degenerate), each (3, ..., 1)) and the
    edge slopes (..., 3).
    """
    px, pz = _piece_first(xs)[..., None], _piece_first(zs)[..., None]  # (3, ..., 1)
    qx, qz = px[_NEXT], pz[_NEXT]
    dx, dz = qx - px, qz - pz
    length = np.sqrt(dx * dx + dz * dz)
    nx, nz = -dz / length, dx / length
    sgn = np.where(nz > 0, -1.0, 1.0)  # the downward normal (x * -1.0 == -x exactly)
    nx *= sgn
    nz *= sgn
    rnx = r * nx
    rnz = r * nz
    ax, az = px + rnx, pz + rnz
    bx, bz = qx + rnx, qz + rnz
    lo = np.minimum(ax, bx)
    hi = np.maximum(ax, bx)
    bxa = bx - ax
    denom = np.where(np.abs(bxa) < 1e-9, 1e-9, bxa)
    adx = np.abs(dx)
    slope = dz / np.where(adx < 1e-9, 1e-9, dx)
    sl = slope[..., 0]
    return (ax, az, bz - az, denom, lo, hi, adx > 1e-6), sl.transpose(tuple(range(1, sl.ndim)) + (0,))


def envelope_pieces(xs: FloatArray, zs: FloatArray, r: float, x: FloatArray,
                    edges=None) -> tuple[FloatArray, NDArray[np.intp]]:
    """Lowest hull point above ``x`` (+inf outside) and which piece gives it (see NO_PIECE).

    The values are those of the original piece-by-piece minimum bit for bit (same float
    operations per piece; ties go to the lowest piece index, like a running strict
    minimum); the slope is left to :func:`envelope_slope`, so that callers compute it
    only where they need it. The three circles and the three edges are each evaluated
    in one vectorised pass (piece index first).
    """
    x = np.asarray(x, dtype=float)
    shape = np.broadcast_shapes(x.shape, xs.shape[:-1] + (1,))
    v = np.empty((6,) + shape)
    r2 = r * r
    cx = _piece_first(xs)[..., None]
    cz = _piece_first(zs)[..., None]
    dx = np.subtract(x, cx, out=v[:3])
    outside = np.abs(dx) > r
    t = np.multiply(dx, dx, out=dx)
    t = np.subtract(r2, t, out=t)
    np.maximum(t, 1e-12, out=t)
    np.sqrt(t, out=t)
    np.subtract(cz, t, out=t)
    mask_to(t, outside)
    if edges is None:
        edges, _ = _edge_terms(xs, zs, r)
    ax, az, dbz, denom, lo, hi, nondeg = edges
    t = np.subtract(x, ax, out=v[3:])
    np.multiply(t, dbz, out=t)
    np.divide(t, denom, out=t)
    np.add(az, t, out=t)
    ok = (x >= lo) & (x <= hi)
    ok &= nondeg
    np.logical_not(ok, out=ok)
    mask_to(t, ok)
    g = v.min(0)
    win = np.argmin(v, axis=0)
    win[g == np.inf] = NO_PIECE
    return g, win


def envelope_slope(cx: FloatArray, r: float, x: FloatArray, win: NDArray[np.intp],
                   edge_slope: FloatArray) -> FloatArray:
    """Hull slope at ``x`` given the piece ``win`` (from :func:`envelope_pieces`).

    ``cx``: x of the circle centre of that piece (any value for the edges and none),
    ``edge_slope``: slope of that edge (any value for circles). Element-wise arrays.
    """
    dx = x - cx
    root = np.sqrt(np.maximum(r * r - dx * dx, 1e-12))
    cs = _clip(dx / root, -1e3, 1e3)
    return np.where(win < 3, cs, np.where(win == NO_PIECE, 0.0, edge_slope))


def lower_envelope(xs: FloatArray, zs: FloatArray, r: float, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Lowest hull point above abscissa ``x`` and the hull's slope there.

    ``xs``, ``zs``: axle centres (..., 3); ``x``: (..., C) abscissas (broadcast against
    the leading dims of xs). Returns (g, slope) of shape (..., C); +inf where x is
    outside the hull's horizontal extent. The hull is the union of the three edge
    capsules, so its lower envelope is the minimum of the three circles' lower arcs and
    the three edges' offset segments (offset by r along the downward normal).
    """
    x = np.asarray(x, dtype=float)
    edges, es = _edge_terms(xs, zs, r)
    g, wi = envelope_pieces(xs, zs, r, x, edges)
    cx = np.take_along_axis(np.broadcast_to(xs, g.shape[:-1] + (3,)), np.minimum(wi, 2), -1)
    esl = np.take_along_axis(np.broadcast_to(es, g.shape[:-1] + (3,)), np.clip(wi - 3, 0, 2), -1)
    return g, envelope_slope(cx, r, np.broadcast_to(x, g.shape), wi, esl)
