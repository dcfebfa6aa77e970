"""Compiled inner loop of the quasi-static simulator: resting hull poses on stair columns.

One pass per candidate pose over the columns near the robot gives the rest height, the
contacts, the frontmost contact's climb angle, the drive contact's track tangent and the
slack belly's nosing. The float operations are those of :func:`model.envelope_pieces` and
:func:`model.envelope_slope` in the same order, so the values equal the vectorised model's
(``tests/test_climbing_rest_kernel.py`` checks it); the vectorised form spends most of its
time in numpy's per-call overhead on (poses x columns x pieces) temporaries, this loop none.

Geometry (world plane, m; see :mod:`model`): the hull is the axle triangle widened by the
pulley radius ``r``; a column ``c`` of the stair is the tread at height ``h[c]`` over
``[a[c], b[c]]``. numba compiles it at the first call (cached on disk afterwards).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: the simulator's column offset (a column's left end is tested at a + EPS_COL)
EPS_COL = 1e-6
#: piece indices of :func:`model.envelope_pieces` (0-2 circles, 3-5 edges, 6 none)
NO_PIECE = 6


@njit(cache=True, nogil=True)
def rest_columns(xs: np.ndarray, zs: np.ndarray, lo: np.ndarray, hi: np.ndarray, a: np.ndarray, b: np.ndarray,
                 h: np.ndarray, r: float, contact_tol: float, max_climb_angle: float, l1: float,
                 belly: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rest of the poses (B, K) on the columns (B, C).

    ``xs``, ``zs``: axle centres (B, K, 3) of poses with the rear axle at z = 0; ``lo``, ``hi``:
    the hulls' horizontal extents (B, K); ``a``, ``b``, ``h``: the columns of each row (B, C).
    Returns (z, front_angle, front_x, drive_angle, belly_s), each (B, K):
    the height to lift each pose to rest on the columns (m; -inf: no column under it), the
    climb angle (rad) and abscissa (m) of the frontmost contact, the track tangent angle at
    the frontmost contact at most ``max_climb_angle`` steep (0 if none), and, with ``belly``,
    the chord abscissa from the rear tangent point (m) of the rearmost nosing touching the
    belly span A1-A2 between its tangent points (NaN if none; all NaN without ``belly``).
    """
    bsz, kc = lo.shape
    ncol = a.shape[1]
    r2 = r * r
    z_out = np.empty((bsz, kc))
    fa_out = np.empty((bsz, kc))
    fx_out = np.empty((bsz, kc))
    da_out = np.empty((bsz, kc))
    bs_out = np.full((bsz, kc), np.nan)
    lift = np.empty(ncol)
    xe = np.empty(ncol)
    win = np.empty(ncol, dtype=np.int64)
    ang = np.empty(ncol)
    e_ax = np.empty(3)
    e_az = np.empty(3)
    e_dbz = np.empty(3)
    e_den = np.empty(3)
    e_lo = np.empty(3)
    e_hi = np.empty(3)
    e_ok = np.empty(3, dtype=np.bool_)
    e_sl = np.empty(3)
    for i in range(bsz):
        for k in range(kc):
            # the three offset edges A1-A2, A2-A3, A3-A1 (model._edge_terms)
            for j in range(3):
                q = (j + 1) % 3
                px, pz = xs[i, k, j], zs[i, k, j]
                dx, dz = xs[i, k, q] - px, zs[i, k, q] - pz
                length = math.sqrt(dx * dx + dz * dz)
                nx, nz = -dz / length, dx / length
                if nz > 0:
                    nx, nz = -nx, -nz
                rnx, rnz = r * nx, r * nz
                ax, az = px + rnx, pz + rnz
                bx, bz = xs[i, k, q] + rnx, zs[i, k, q] + rnz
                e_ax[j], e_az[j] = ax, az
                e_lo[j], e_hi[j] = min(ax, bx), max(ax, bx)
                bxa = bx - ax
                e_den[j] = 1e-9 if abs(bxa) < 1e-9 else bxa
                e_dbz[j] = bz - az
                e_ok[j] = abs(dx) > 1e-6
                e_sl[j] = dz / (1e-9 if abs(dx) < 1e-9 else dx)
            lowest = 0
            for j in range(1, 3):
                if zs[i, k, j] < zs[i, k, lowest]:
                    lowest = j
            xstar = xs[i, k, lowest]
            zmax = -np.inf
            for c in range(ncol):
                ae = a[i, c] + EPS_COL
                x = min(max(xstar, ae), b[i, c])
                xe[c] = x
                g = np.inf
                w = NO_PIECE
                for j in range(3):  # the lower arcs of the pulleys
                    dx = x - xs[i, k, j]
                    if abs(dx) <= r:
                        v = zs[i, k, j] - math.sqrt(max(r2 - dx * dx, 1e-12))
                        if v < g:
                            g, w = v, j
                for j in range(3):  # the offset edges
                    if e_ok[j] and e_lo[j] <= x <= e_hi[j]:
                        v = e_az[j] + (x - e_ax[j]) * e_dbz[j] / e_den[j]
                        if v < g:
                            g, w = v, 3 + j
                win[c] = w
                if ae <= hi[i, k] and b[i, c] >= lo[i, k]:
                    lift[c] = h[i, c] - g
                else:
                    lift[c] = -np.inf
                if lift[c] > zmax:
                    zmax = lift[c]
            z_out[i, k] = zmax
            # contacts: the climb angle of the hull there (model.envelope_slope)
            fidx, fbest = 0, -np.inf
            didx, dbest = 0, -np.inf
            bs = np.inf
            for c in range(ncol):
                ang[c] = 0.0
                if not lift[c] >= zmax - contact_tol:
                    continue
                x = xe[c]
                w = win[c]
                if w < 3:
                    dx = x - xs[i, k, w]
                    slope = min(max(dx / math.sqrt(max(r2 - dx * dx, 1e-12)), -1e3), 1e3)
                elif w == NO_PIECE:
                    slope = 0.0
                else:
                    slope = e_sl[w - 3]
                ang[c] = math.atan(slope)
                if x > fbest:
                    fidx, fbest = c, x
                if ang[c] <= max_climb_angle and x > dbest:
                    didx, dbest = c, x
                if belly and w == 3 and xstar < a[i, c] + EPS_COL:
                    u = (x - e_ax[0]) / e_den[0]
                    if 0.0 < u < 1.0 and e_den[0] > 0.0:
                        bs = min(bs, u * l1)
            fa_out[i, k] = ang[fidx]
            fx_out[i, k] = fbest
            da_out[i, k] = ang[didx] if dbest > -np.inf else 0.0
            if bs < np.inf:
                bs_out[i, k] = bs
    return z_out, fa_out, fx_out, da_out, bs_out
