"""Quasi-static 2-D stair simulator of B2P2, vectorised over a batch of robots (§5.5.2).

Each batch element is one robot (one controller) on its own stair. One step of the
simulation is ``drive_step`` metres of belt travel (``drive_step / speed`` seconds):

1. sensors: the level infrared ray from the stabilised support (range, noise), the
   chassis inclination beta = gamma - theta (5.5) with inclinometer noise;
2. the controller gives a theta command; theta follows it at the joint's rate limit,
   l follows the relaxed-mode elongation at the lead screw's rate;
3. drive: the robot is translated by ``drive_step`` along the track tangent at the
   driving contact (the frontmost contact whose tangent is climbable, else the
   horizontal), then *settled*: a local search over rotations of the pitch around the
   previous value, each candidate dropped vertically onto the stair (the hull = axle
   triangle widened by the pulley radius, tested against the stair as columns), keeps
   the lowest centre of gravity among the admissible candidates (no lift beyond a
   small tolerance; for a drive, the new frontmost contact must be climbable: its
   track tangent at most ``Calibration.max_climb_angle`` above the horizontal);
4. if no drive candidate is admissible, the robot is blocked (the track slips): only the
   posture change is applied, or nothing if it would push into the stair (the motor
   stalls);
5. a second settling pass (gravity only), then the static criterion: the CoG
   projection behind the rearmost contact (or beta beyond ``tip_pitch``) is a tip-over.

In relaxed mode the belt is slack: a nosing under the belly span presses into it
(``model.hug_depth``, thesis §3.1.2.1), and the CoG that the settling and the static
criterion use is that of the robot sitting that much lower on the nosing (see ``_hugged``).

Descent (a batch built by ``StairBatch.descending_from``: the robot starts on the top landing
facing down the stair): the same steps, with the forward criterion added to the static one.
A CoG past the frontmost contact (the robot balanced on a nosing, its nose over the drop)
tips the robot forward about that contact until the hull meets the stair ahead
(``DROP_ANGLES``, up to 60 deg): a drop, if the CoG is then over the new support (the lowered
front part caught the tread below), else, held for ``tip_steps``, a forward tip-over. Success
is the rear axle past the bottom edge (``StairBatch.last_nosing``) by ``goal_margin``;
``steps_climbed`` counts the edges passed, i.e. the steps gone down; ``beta_max`` is the
largest |beta|, nose-down as nose-up. The policy sees the signed beta (the descent network
takes it unfloored: ``network.DESCENT_NETWORK``).

The run of an element ends on success (rear axle past the last nosing), tip-over,
stuck (no progress for ``stuck_time``), the step budget, or an abort: the controller's
safety layer (the ``stair_climber`` node's ``ClimberCore``) disengages when the measured
inclination passes its tip-over margin and the tracks stop; the robot then stays where it
is unless that pose is statically unstable (then it is a tip-over).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .model import (
    PlanarRobot,
    _clip,
    axles,
    axles_and_cog,
    envelope_pieces,
    hug_depth,
    ir_sensor_position,
    track_slack,
)
from .rest_kernel import rest_columns
from .stairsets import StairBatch

EPS_COL = 1e-6


@dataclass(frozen=True)
class SimConfig:
    """Simulation parameters (SI). Defaults are the ones used for training."""

    speed: float = 0.20  # m/s forward belt speed while climbing
    drive_step: float = 0.01  # m of belt travel per step
    start_gap: float = 0.5  # m from the front pulley to the first riser at start
    ir_min: float = 0.03  # m, SHARP set of chapter 5: 3 to 80 cm
    ir_max: float = 0.80
    ir_noise_rel: float = 0.03  # relative std of the range noise
    ir_noise_abs: float = 0.005  # m, absolute std
    incl_noise: float = float(np.radians(0.5))  # rad, std of beta = gamma - theta
    settle_angles: tuple[float, ...] = tuple(np.radians(
        [0.0, 0.1, -0.1, 0.3, -0.3, 0.6, -0.6, 1.0, -1.0, 1.6, -1.6, 2.4, -2.4, 3.2, -3.2]))
    column_window: int = 8  # columns tested per robot (the robot spans < 0.9 m; treads >= 0.15 m)
    lift_tol: float = 0.002  # m a drive may raise the CoG beyond what the translation does
    contact_tol: float = 0.003  # m: columns this close to bearing are contacts
    tip_pitch: float = float(np.radians(80.0))
    #: s: the pitch rate (``SimResult.beta_rate_max``, the fitness's) is the mean rate over this
    #: window, an inclinometer's view. One step's pitch change is bounded by the settling search
    #: (two passes of at most ``settle_angles``' 3.2 deg per 0.05 s step: 128 deg/s), so a
    #: per-step rate sits at that bound whenever the robot drops off a nosing, for every controller.
    rate_window: float = 0.25
    tip_steps: int = 4  # consecutive steps with the CoG behind the rearmost contact -> tip-over
    stuck_time: float = 3.0  # s without 1 cm of progress -> stuck
    goal_margin: float = 0.08  # m past the last nosing for the rear axle: success
    budget_factor: float = 2.5  # step budget = factor x path length / drive_step + 100
    initial_theta: float = 0.0
    #: The climber's tip-over margin (``ClimberConfig.max_inclination``, node parameter
    #: ``max_inclination_deg``): |measured beta| beyond it disengages and stops the robot.
    #: None: no safety layer (the bare network drives on until it tips over).
    abort_inclination: float | None = float(np.radians(65.0))


class Policy(Protocol):
    """Maps observations of a batch to theta commands (rad), shape (B,)."""

    def __call__(self, distance: np.ndarray, beta: np.ndarray, theta: np.ndarray) -> np.ndarray: ...


@dataclass
class SimResult:
    """Per-element outcome (arrays of shape (B,)) and optional traces (T, B)."""

    progress: np.ndarray  # fraction of the path done, [0, 1]
    x_end: np.ndarray  # m, rear axle x at the end
    success: np.ndarray  # bool
    tipped: np.ndarray  # bool
    stuck: np.ndarray  # bool
    aborted: np.ndarray  # bool: the safety layer stopped the robot (beyond the tip-over margin)
    steps_climbed: np.ndarray  # int, nosings passed by the rear axle
    beta_max: np.ndarray  # rad, max |beta|
    beta_rate_max: np.ndarray  # rad/s, max |d beta / dt| over SimConfig.rate_window
    theta_move_mean: np.ndarray  # rad per step, mean |delta theta|
    time: np.ndarray  # s simulated
    blocked_fraction: np.ndarray
    trace: dict[str, np.ndarray] | None = None

    def row(self, i: int) -> dict[str, float]:
        return {k: float(getattr(self, k)[i]) for k in (
            "progress", "x_end", "success", "tipped", "stuck", "aborted", "steps_climbed", "beta_max",
            "beta_rate_max", "theta_move_mean", "time", "blocked_fraction")}


@dataclass
class _Rest:
    z: np.ndarray  # (B,K) rear-axle height resting on the stair
    cog_x: np.ndarray  # (B,K)
    cog_z: np.ndarray  # (B,K)
    front_angle: np.ndarray  # (B,K) climb angle of the frontmost contact
    front_x: np.ndarray
    drive_angle: np.ndarray  # (B,K) tangent angle of the frontmost climbable contact (or 0)
    cog_z_rigid: np.ndarray  # (B,K) CoG height of the rigid pose (the traction bound's), m


def _column_window(a: np.ndarray, b: np.ndarray, h: np.ndarray, j0: np.ndarray, width: int,
                   lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Columns [j0, j0 + width) of each row (B, C), trimmed to those that can touch [lo, hi] (B,).

    A column with ``b < lo`` or ``a + EPS_COL > hi`` touches no hull in that extent: it can
    only ever be masked out, so dropping it changes no result. The columns of a row are
    sorted (a and b ascending), so the ones left are a contiguous range. The window keeps
    one width for the batch (the widest row) and stays inside [j0, j0 + width); a row
    with no such column keeps its whole window.
    """
    ncol = a.shape[1]
    s = np.maximum(j0, (b < lo[:, None]).sum(1))
    e = np.minimum(j0 + width, (a + EPS_COL <= hi[:, None]).sum(1)) - 1
    empty = s > e
    if empty.any():
        s = np.where(empty, j0, s)
        e = np.where(empty, j0 + width - 1, e)
    w = int((e - s).max()) + 1
    if w >= ncol:
        return a, b, h
    start = np.minimum(s, j0 + width - w)
    cols = start[:, None] + np.arange(w)[None, :]
    rr = np.arange(a.shape[0])[:, None]
    return a[rr, cols], b[rr, cols], h[rr, cols]


def _rest(m: PlanarRobot, st: StairBatch, cfg: SimConfig, x1: np.ndarray, beta: np.ndarray,
          theta: np.ndarray, l: np.ndarray, rows: np.ndarray | None = None) -> _Rest:
    """Rest the robots at rear-axle abscissa x1 (B,) for candidate pitches beta (B,K)."""
    a = st.a if rows is None else st.a[rows]
    b = st.b if rows is None else st.b[rows]
    h = st.h if rows is None else st.h[rows]
    x1 = np.broadcast_to(x1 if x1.ndim == 2 else x1[:, None], beta.shape)
    bsz, kc = beta.shape
    zero = np.zeros_like(beta)
    xs, zs, gx, gz = axles_and_cog(m, x1, zero, beta, theta[:, None], l[:, None])  # (B,K,3), (B,K)
    r = m.r
    lo = xs.min(-1) - r
    hi = xs.max(-1) + r
    ncol = a.shape[1]
    if ncol > cfg.column_window:
        # only the columns near the robot: from the one under its rear end
        j0 = _clip((b < (x1.min(-1) - 0.15)[:, None]).sum(-1), 0, ncol - cfg.column_window)
        width = cfg.column_window
    else:
        j0, width = np.zeros(bsz, dtype=np.intp), ncol
    a_full, b_full, h_full = a, b, h
    a, b, h = _column_window(a, b, h, j0, width, lo.min(-1), hi.max(-1))
    if a.shape[1] < width:
        rest = _rest_columns(m, cfg, xs, zs, lo, hi, a, b, h)
        if np.isfinite(rest[0]).all():
            return _hugged(m, theta, l, beta, rest, gx, gz)
        # a candidate touches none of the kept columns: use the whole window (as the
        # un-trimmed computation does, its result then depends on every column)
    if ncol > width:
        cols = j0[:, None] + np.arange(width)[None, :]
        rr = np.arange(bsz)[:, None]
        a, b, h = a_full[rr, cols], b_full[rr, cols], h_full[rr, cols]
    else:
        a, b, h = a_full, b_full, h_full
    rest = _rest_columns(m, cfg, xs, zs, lo, hi, a, b, h)
    return _hugged(m, theta, l, beta, rest, gx, gz)


def _hugged(m: PlanarRobot, theta: np.ndarray, l: np.ndarray, beta: np.ndarray, rest, gx: np.ndarray,
            gz: np.ndarray) -> _Rest:
    """The _Rest of the poses, the CoG moved by the slack belly's hug (thesis §3.1.2.1).

    A nosing under the belly presses into the slack span by :func:`hug_depth`, so the robot
    sits that much lower on it, along the chassis normal. The hull stays the rigid convex one
    (the local search of the settling needs it); the CoG the settling minimises and the static
    criterion tests is the hugged one, which is what decides the mass transfer; the traction
    bound of a drive keeps the rigid pose's CoG (``cog_z_rigid``): leaving the pressed-in
    nosing is the belt's work, not a climb.
    """
    z, front_angle, front_x, drive_angle, belly_s = rest
    gz = gz + z
    if belly_s is None or m.calibration.hug_max_depth <= 0:
        return _Rest(z, gx, gz, front_angle, front_x, drive_angle, gz)
    slack = track_slack(m, theta, l)[:, None]
    d = np.where(np.isfinite(belly_s), hug_depth(m, np.nan_to_num(belly_s), slack), 0.0)
    return _Rest(z, gx + d * np.sin(beta), gz - d * np.cos(beta), front_angle, front_x, drive_angle, gz)


def _rest_columns(m: PlanarRobot, cfg: SimConfig, xs: np.ndarray, zs: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                  a: np.ndarray, b: np.ndarray, h: np.ndarray):
    """Rest of the poses (B,K) on the columns (B,C): (z, front_angle, front_x, drive_angle, belly_s).

    ``belly_s`` is None without a slack belly model or when no nosing touches a belly span.
    """
    belly = m.calibration.hug_max_depth > 0
    z, front_angle, front_x, drive_angle, belly_s = rest_columns(
        np.ascontiguousarray(xs), np.ascontiguousarray(zs), np.ascontiguousarray(lo), np.ascontiguousarray(hi),
        np.ascontiguousarray(a), np.ascontiguousarray(b), np.ascontiguousarray(h), m.r, cfg.contact_tol,
        m.calibration.max_climb_angle, m.l1, belly)
    if not belly or np.isnan(belly_s).all():
        belly_s = None
    return z, front_angle, front_x, drive_angle, belly_s


def support_interval(m: PlanarRobot, st: StairBatch, cfg: SimConfig, x1: np.ndarray, z1: np.ndarray,
                     beta: np.ndarray, theta: np.ndarray, l: np.ndarray,
                     rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Rearmost and frontmost contact points of resting poses (B,): the 2-D support polygon.

    Returns (x_rear, x_front, z_rear, z_front), m.

    On each column the contact set of the convex hull is an interval whose ends are
    among the pulleys' lowest points and the nosing, so those points are tested.
    """
    a = st.a if rows is None else st.a[rows]
    b = st.b if rows is None else st.b[rows]
    h = st.h if rows is None else st.h[rows]
    xs, zs = axles(m, x1, z1, beta, theta, l)  # (B,3)
    lo = xs.min(-1) - m.r
    hi = xs.max(-1) + m.r
    bsz = xs.shape[0]
    a, b, h = _column_window(a, b, h, np.zeros(bsz, dtype=np.intp), a.shape[1], lo, hi)
    ae = a + EPS_COL
    pts = np.empty(a.shape + (4,))
    pts[..., :3] = xs[:, None, :]
    pts[..., 3] = ae
    pts = _clip(pts, ae[..., None], b[..., None], out=pts)  # (B,C,4)
    inside = (pts >= lo[:, None, None]) & (pts <= hi[:, None, None])
    g, _ = envelope_pieces(xs[:, None, :], zs[:, None, :], m.r, pts)
    touch = inside & (g <= h[..., None] + cfg.contact_tol)
    flat_r = np.where(touch, pts, np.inf).reshape(bsz, -1)
    flat_f = np.where(touch, pts, -np.inf).reshape(bsz, -1)
    ir = np.argmin(flat_r, -1)
    jf = np.argmax(flat_f, -1)
    rr = np.arange(bsz)
    rear = flat_r[rr, ir]
    front = flat_f[rr, jf]
    zr = h[rr, ir // 4]  # the column of the point (4 points per column)
    zf = h[rr, jf // 4]
    # no contact at all (free fall): pivot about the rear axle
    none = ~np.isfinite(rear)
    rear = np.where(none, x1, rear); zr = np.where(none, z1 - m.r, zr)
    front = np.where(none, x1, front); zf = np.where(none, z1 - m.r, zf)
    return rear, front, zr, zf


def _rotated(x1: np.ndarray, z1: np.ndarray, beta: np.ndarray, ox: np.ndarray, oz: np.ndarray,
             angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses (B,) rotated about the points (ox, oz) by each of ``angles`` (K,), nose-up > 0:
    x1, z1, beta of shape (B, K)."""
    c, s_ = np.cos(angles)[None, :], np.sin(angles)[None, :]
    dx = (x1 - ox)[:, None]
    dz = (z1 - oz)[:, None]
    return ox[:, None] + c * dx - s_ * dz, oz[:, None] + s_ * dx + c * dz, beta[:, None] + angles[None, :]


def _pivot_candidates(x1: np.ndarray, z1: np.ndarray, beta: np.ndarray, px: np.ndarray, pz: np.ndarray,
                      qx: np.ndarray, qz: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses rotated about pivot P (rear contact) and Q (front contact): x1, z1, beta of shape (B, 2K)."""
    p, q = _rotated(x1, z1, beta, px, pz, angles), _rotated(x1, z1, beta, qx, qz, angles)
    return tuple(np.concatenate([a, b], 1) for a, b in zip(p, q))  # type: ignore[return-value]


#: rad: the rock-back search, nose-up about the rear contact (0.5 deg steps up to 15 deg)
ROCK_ANGLES = np.radians(np.arange(0.5, 15.01, 0.5))
#: rad: the drop search going down, nose-down about the front contact (0.5 deg steps up to
#: 60 deg): a descending robot whose CoG passes the nosing it rests on tips forward about it
#: until its lowered front part (or its nose) meets the stair ahead
DROP_ANGLES = -np.radians(np.arange(0.5, 60.01, 0.5))


def _rock(m: PlanarRobot, st: StairBatch, cfg: SimConfig, x1: np.ndarray, z1: np.ndarray, beta: np.ndarray,
          theta: np.ndarray, l: np.ndarray, px: np.ndarray, pz: np.ndarray, rows: np.ndarray,
          forward: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Robots (B,) whose CoG is outside their support, rotated about the contact (px, pz) it
    passed (the rearmost one nose-up, ``ROCK_ANGLES``; with ``forward`` the frontmost one
    nose-down, ``DROP_ANGLES``) until the hull meets the stair there, rested there.

    Returns (caught, x1, z1, beta): ``caught`` where that pose exists, is below ``tip_pitch``
    and has its (hugged) CoG over its new support, i.e. the robot rocks back (or drops
    forward) onto the stair instead of tipping over; the pose (m, m, rad) is meaningful where
    caught.
    """
    cx1, cz1, cb = _rotated(x1, z1, beta, px, pz, DROP_ANGLES if forward else ROCK_ANGLES)
    rd = _rest(m, st, cfg, cx1, cb, theta, l, rows=rows)
    hit = rd.z > cz1 + cfg.lift_tol  # the rotated hull reaches into the stair: it met it there
    j = np.argmax(hit, -1)
    bx, bz, bb, gx = _pick(cx1, j), _pick(rd.z, j), _pick(cb, j), _pick(rd.cog_x, j)
    rx, fx, _, _ = support_interval(m, st, cfg, bx, bz, bb, theta, l, rows=rows)
    over = (gx <= fx + 1e-3) if forward else (gx >= rx - 1e-3)
    caught = hit.any(-1) & over & (np.abs(bb) < cfg.tip_pitch)
    return caught, bx, bz, bb


def _choose(rest: _Rest, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the admissible candidate with the lowest CoG; and whether any exists."""
    score = np.where(ok, rest.cog_z, np.inf)
    k = np.argmin(score, axis=-1)
    return k, ok.any(-1)


def _pick(arr: np.ndarray, k: np.ndarray) -> np.ndarray:
    return arr[np.arange(arr.shape[0]), k]


def measure_distance(m: PlanarRobot, st: StairBatch, x1: np.ndarray, z1: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """True level-ray range from the IR support to the first face ahead (m; inf if none)."""
    sx, sz = ir_sensor_position(m, x1, z1, beta)
    ahead = (st.a > sx[:, None]) & (st.h >= sz[:, None]) & (st.a < 1e8)
    d = np.where(ahead, st.a - sx[:, None], np.inf).min(-1)
    return d


def simulate(policy: Policy | Callable[..., np.ndarray], stairs: StairBatch, model: PlanarRobot | None = None,
             cfg: SimConfig | None = None, noise_seeds: np.ndarray | int | None = 0,
             record: bool = False, max_steps: int | None = None) -> SimResult:
    """Simulate B robots at once; element i runs ``policy`` row i on stair i.

    ``noise_seeds``: one int per element (or one for all); the sensor noise of element i
    depends only on its seed, so a batch gives the same results as one-by-one runs.
    ``None`` disables the noise.
    """
    m = model or PlanarRobot.from_robot()
    cfg = cfg or SimConfig()
    bsz = stairs.size
    dt = cfg.drive_step / cfg.speed
    front_len = m.l1 + m.l2 + float(m.relaxed_elongation(cfg.initial_theta)) + m.r
    x1 = stairs.first_riser - cfg.start_gap - front_len
    x_start = x1.copy()
    x_goal = stairs.last_nosing + cfg.goal_margin
    path = x_goal - x_start
    budget = np.ceil(cfg.budget_factor * path / cfg.drive_step).astype(int) + 100  # per element
    if max_steps is not None:
        budget = np.minimum(budget, max_steps)
    n_max = int(budget.max())
    theta = np.full(bsz, cfg.initial_theta)
    l = m.relaxed_elongation(theta)
    beta = np.zeros(bsz)

    # Noise streams, one per element.
    if noise_seeds is None:
        n_ir_rel = np.zeros((n_max, bsz)); n_ir_abs = np.zeros((n_max, bsz)); n_b = np.zeros((n_max, bsz))
    else:
        seeds = np.broadcast_to(np.asarray(noise_seeds, dtype=np.int64), (bsz,))
        n_ir_rel = np.empty((n_max, bsz)); n_ir_abs = np.empty((n_max, bsz)); n_b = np.empty((n_max, bsz))
        cache: dict[int, np.ndarray] = {}
        for i, s in enumerate(seeds):
            s = int(s)
            if s not in cache:
                # (n_max, 3): the stream of step t does not depend on n_max
                cache[s] = np.random.default_rng([s, 0xB2B2]).standard_normal((n_max, 3)).T
            n_ir_rel[:, i], n_ir_abs[:, i], n_b[:, i] = cache[s]
        n_ir_rel *= cfg.ir_noise_rel; n_ir_abs *= cfg.ir_noise_abs; n_b *= cfg.incl_noise

    zero_c = np.zeros((1, 1))
    rest0 = _rest(m, stairs, cfg, x1, beta[:, None] + zero_c, theta, l)
    z1 = rest0.z[:, 0]
    drive_angle = rest0.drive_angle[:, 0]
    cogz_now = rest0.cog_z_rigid[:, 0].copy()  # the traction bound's (rigid pose) CoG height
    angs = np.asarray(cfg.settle_angles)
    rx0, fx0, rz0, fz0 = support_interval(m, stairs, cfg, x1, z1, beta, theta, l)
    piv = [rx0, rz0, fx0, fz0]

    active = np.ones(bsz, dtype=bool)
    success = np.zeros(bsz, dtype=bool)
    tipped = np.zeros(bsz, dtype=bool)
    stuck = np.zeros(bsz, dtype=bool)
    aborted = np.zeros(bsz, dtype=bool)
    best_x = x1.copy()
    best_t = np.zeros(bsz)
    beta_max = np.zeros(bsz)
    rate_max = np.zeros(bsz)
    dtheta_sum = np.zeros(bsz)
    blocked_n = np.zeros(bsz)
    behind_n = np.zeros(bsz, dtype=int)
    steps = np.zeros(bsz)
    stuck_steps = int(round(cfg.stuck_time / dt))
    rate_steps = max(1, int(round(cfg.rate_window / dt)))
    beta_ago = np.tile(beta, (rate_steps, 1))  # ring: beta rate_steps steps ago, slot t % rate_steps
    tr: dict[str, list[np.ndarray]] = {k: [] for k in ("x1", "z1", "beta", "theta", "l", "distance")}

    for t in range(n_max):
        if not active.any():
            break
        idx = np.flatnonzero(active)
        sx1, sz1, sb, sth, sl = x1[idx], z1[idx], beta[idx], theta[idx], l[idx]
        sub = stairs.rows(idx)
        # 1. sensors
        d_true = measure_distance(m, sub, sx1, sz1, sb)
        d = d_true * (1.0 + n_ir_rel[t, idx]) + n_ir_abs[t, idx]
        d = np.where(np.isfinite(d_true), _clip(d, cfg.ir_min, cfg.ir_max), cfg.ir_max)
        d = np.where(d_true > cfg.ir_max, cfg.ir_max, d)
        b_meas = sb + n_b[t, idx]
        if cfg.abort_inclination is not None:
            stop = np.abs(b_meas) > cfg.abort_inclination
            if stop.any():
                # disengaged: the tracks stop and the robot stays, unless it is already
                # falling (CoG behind the rearmost contact: counted by behind_n)
                si = idx[stop]
                falling = behind_n[si] > 0
                tipped[si] |= falling
                aborted[si] |= ~falling
                active[si] = False
                keep = ~stop
                idx = idx[keep]
                if idx.size == 0:
                    continue
                sx1, sz1, sb, sth, sl = sx1[keep], sz1[keep], sb[keep], sth[keep], sl[keep]
                sub = stairs.rows(idx)
                d, b_meas = d[keep], b_meas[keep]
        # 2. controller and joints
        cmd = np.asarray(policy(d, b_meas, sth, rows=idx) if getattr(policy, "takes_rows", False)
                         else policy(d, b_meas, sth), dtype=float)
        # NaN -> 0 (+-inf end at the limits, as np.nan_to_num then the clip did)
        cmd = _clip(np.where(np.isnan(cmd), 0.0, cmd), m.theta_min, m.theta_max)
        dth_max = m.theta_rate * dt
        nth = sth + _clip(cmd - sth, -dth_max, dth_max)
        l_target = m.relaxed_elongation(nth)
        dl_max = m.l_rate * dt
        nl = sl + _clip(l_target - sl, -dl_max, dl_max)
        # 3. drive along the tangent at the driving contact, then rotations about the
        #    (translated) contacts
        da = drive_angle[idx]
        ddx, ddz = cfg.drive_step * np.cos(da), cfg.drive_step * np.sin(da)
        prx, prz, pfx, pfz = piv[0][idx], piv[1][idx], piv[2][idx], piv[3][idx]
        cz_prev = cogz_now[idx]
        cx1, cz1, cb = _pivot_candidates(sx1 + ddx, sz1 + ddz, sb, prx + ddx, prz + ddz, pfx + ddx, pfz + ddz, angs)
        rd = _rest(m, sub, cfg, cx1, cb, nth, nl)
        # traction bounds how fast the drive can raise the CoG (the climbable slope)
        cz_t = cz_prev + cfg.drive_step * np.sin(m.calibration.max_climb_angle)
        ok_d = (rd.z <= cz1 + cfg.lift_tol) & (rd.cog_z_rigid <= cz_t[:, None] + cfg.lift_tol) \
            & (rd.front_angle <= m.calibration.max_climb_angle) & (np.abs(cb) < cfg.tip_pitch + 0.2)
        kd, any_d = _choose(rd, ok_d)
        # 4. blocked: posture change only (the front part may lift the robot by as much
        #    as its pulley moved), else nothing (the motor stalls)
        nx1, nb, nz1 = _pick(cx1, kd), _pick(cb, kd), _pick(rd.z, kd)
        any_p = np.zeros_like(any_d)
        bl = np.flatnonzero(~any_d)  # only the blocked robots try the posture change alone
        if bl.size:
            px1, pz1, pb = _pivot_candidates(sx1[bl], sz1[bl], sb[bl], prx[bl], prz[bl], pfx[bl], pfz[bl], angs)
            rp = _rest(m, sub, cfg, px1, pb, nth[bl], nl[bl], rows=bl)
            move = np.abs(nth[bl] - sth[bl]) * (m.l2 + nl[bl] + m.r) + np.abs(nl[bl] - sl[bl])
            ok_p = (rp.z <= pz1 + (cfg.lift_tol + move)[:, None]) \
                & (rp.cog_z_rigid <= (cz_prev[bl] + cfg.lift_tol + move)[:, None])
            kp, ap = _choose(rp, ok_p)
            any_p[bl] = ap
            nx1[bl] = np.where(ap, _pick(px1, kp), sx1[bl])
            nb[bl] = np.where(ap, _pick(pb, kp), sb[bl])
            nz1[bl] = np.where(ap, _pick(rp.z, kp), sz1[bl])
        keep_cfg = ~any_d & ~any_p
        nth = np.where(keep_cfg, sth, nth)
        nl = np.where(keep_cfg, sl, nl)
        blocked_n[idx] += ~any_d
        # 5. gravity: rotations about the contacts that lower the CoG
        grx, gfx, grz, gfz = support_interval(m, sub, cfg, nx1, nz1, nb, nth, nl)
        gx1, gz1, gb = _pivot_candidates(nx1, nz1, nb, grx, grz, gfx, gfz, angs)
        rs = _rest(m, sub, cfg, gx1, gb, nth, nl)
        ok_s = rs.z <= gz1 + cfg.lift_tol
        ok_s[:, 0] = True
        ks, _ = _choose(rs, ok_s)
        nb = _pick(gb, ks)
        nx1 = _pick(gx1, ks)
        nz1 = _pick(rs.z, ks)
        cogx = _pick(rs.cog_x, ks)
        rear_x, front_x, rear_z, front_z = support_interval(m, sub, cfg, nx1, nz1, nb, nth, nl)
        piv[0][idx], piv[1][idx], piv[2][idx], piv[3][idx] = rear_x, rear_z, front_x, front_z
        drive_angle[idx] = _pick(rs.drive_angle, ks)
        cogz_now[idx] = _pick(rs.cog_z_rigid, ks)
        # static criterion: the CoG behind the rearmost contact. A robot balanced on a
        # nosing rocks back onto the support behind it within a step or two (gravity
        # pass); it tips over when it stays behind for tip_steps steps or pitches beyond
        # tip_pitch.
        behind = cogx < rear_x - 1e-3
        ahead = (cogx > front_x + 1e-3) if stairs.descending else np.zeros_like(behind)
        for outside, pivot_x, pivot_z, forward in ((behind, rear_x, rear_z, False), (ahead, front_x, front_z, True)):
            if not outside.any():
                continue
            # balanced on a nosing with the CoG outside it, the robot rocks about that contact
            # (back onto the support behind, or forward down onto the tread ahead) until the
            # hull meets the stair: if the CoG is then over the new support, that is a rock-back
            # or a drop (the settling's small steps can stall short of it), not a tip-over
            bh = np.flatnonzero(outside)
            caught, rx1, rz1, rb = _rock(m, sub, cfg, nx1[bh], nz1[bh], nb[bh], nth[bh], nl[bh],
                                         pivot_x[bh], pivot_z[bh], bh, forward=forward)
            if caught.any():
                ci = bh[caught]
                nx1[ci], nz1[ci], nb[ci] = rx1[caught], rz1[caught], rb[caught]
                rear_x[ci], front_x[ci], rear_z[ci], front_z[ci] = support_interval(
                    m, sub, cfg, nx1[ci], nz1[ci], nb[ci], nth[ci], nl[ci], rows=ci)
                piv[0][idx[ci]], piv[1][idx[ci]], piv[2][idx[ci]], piv[3][idx[ci]] = \
                    rear_x[ci], rear_z[ci], front_x[ci], front_z[ci]
                rc = _rest(m, sub, cfg, nx1[ci], nb[ci][:, None], nth[ci], nl[ci], rows=ci)
                drive_angle[idx[ci]] = rc.drive_angle[:, 0]
                cogz_now[idx[ci]] = rc.cog_z_rigid[:, 0]
                outside[ci] = False
        behind |= ahead  # the CoG outside the support either way: tip_steps of it is a tip-over
        # bookkeeping
        slot = t % rate_steps
        rate = np.abs(nb - beta_ago[slot, idx]) / (rate_steps * dt)
        beta_ago[slot, idx] = nb
        rate_max[idx] = np.maximum(rate_max[idx], rate)
        beta_max[idx] = np.maximum(beta_max[idx], np.abs(nb))
        dtheta_sum[idx] += np.abs(nth - sth)
        steps[idx] += 1
        x1[idx], z1[idx], beta[idx], theta[idx], l[idx] = nx1, nz1, nb, nth, nl
        if record:
            for k, v in (("x1", x1), ("z1", z1), ("beta", beta), ("theta", theta), ("l", l)):
                tr[k].append(v.copy())
            dd = np.full(bsz, np.nan); dd[idx] = d
            tr["distance"].append(dd)
        behind_n[idx] = np.where(behind, behind_n[idx] + 1, 0)
        tip = (behind_n[idx] >= cfg.tip_steps) | (np.abs(nb) > cfg.tip_pitch)
        win = (nx1 >= x_goal[idx]) & ~tip
        improved = nx1 > best_x[idx] + 0.01
        best_x[idx] = np.where(improved, nx1, best_x[idx])
        best_t[idx] = np.where(improved, t, best_t[idx])
        stk = (t - best_t[idx]) >= stuck_steps
        tipped[idx] |= tip
        success[idx] |= win
        stuck[idx] |= stk & ~tip & ~win
        active[idx] = ~(tip | win | stk) & (steps[idx] < budget[idx])

    climbed = (x1[:, None] > stairs.a[:, 1:] + 1e-9) & (stairs.a[:, 1:] < 1e8)
    progress = _clip((x1 - x_start) / path, 0.0, 1.0)
    trace = None
    if record:
        trace = {k: np.array(v) for k, v in tr.items()}
    return SimResult(progress=progress, x_end=x1, success=success, tipped=tipped, stuck=stuck, aborted=aborted,
                     steps_climbed=climbed.sum(-1), beta_max=beta_max, beta_rate_max=rate_max,
                     theta_move_mean=dtheta_sum / np.maximum(steps, 1), time=steps * dt,
                     blocked_fraction=blocked_n / np.maximum(steps, 1), trace=trace)


