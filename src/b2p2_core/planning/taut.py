"""Pull a polyline taut inside its chain of boxes (string pulling), keeping the guarantee.

Input: waypoints P[0..K-1] where segment i (P[i] -> P[i+1]) lies in the closed box
[lo[i], hi[i]] and consecutive boxes share a face (a route of :class:`.graph.BoxGraph`), or
is a fixed segment (a certified bridge) that is kept as it is. Output: a subset of the
waypoints, the first and last kept, whose straight segments still lie in the union of the boxes.

Why a shortcut P[a] -> P[b] is sound: let X_k be the point where its line crosses the plane of
the face between box k-1 and box k (a < k < b). If every X_k lies in that face patch, then
consecutive points of the chain P[a], X_a+1, ..., X_b-1, P[b] lie in one common closed box,
so by convexity the piece of line between them does too; the chain runs continuously from
P[a] to P[b] along the line, so the pieces cover the whole segment (whatever the order of
the X_k). X_k is tested against the patch shrunk by ``margin`` in its other dimensions, far
above the rounding of its computation, so the exact crossing point lies in the closed patch.

Greedy: from each kept waypoint, jump to the farthest later one whose shortcut passes (at
most ``window`` ahead), never across a fixed segment.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def pull_taut(points: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
              fixed: NDArray[np.bool_], margin: NDArray[np.float64] | float,
              window: int = 6) -> NDArray[np.int64]:
    """Indices of the waypoints to keep (increasing, first and last included).

    ``points`` (K, d); ``lo``, ``hi`` (K-1, d) the box of each segment in the points' frame;
    ``fixed`` (K-1,) segments kept as they are (their boxes are ignored); ``margin`` (d,) or
    scalar, in the points' units."""
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    P = np.asarray(points, dtype=float)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    K, d = P.shape
    if K <= 2:
        return np.arange(K)
    fixed = np.asarray(fixed, dtype=bool)
    # points between two segments of the same box go first (their shortcut stays in the box)
    same = (~fixed[:-1] & ~fixed[1:] & np.all(lo[:-1] == lo[1:], axis=1) & np.all(hi[:-1] == hi[1:], axis=1))
    keep = np.concatenate([[True], ~same, [True]])
    idx = np.flatnonzero(keep)
    seg = idx[:-1]  # the box of each merged segment: that of its first original segment
    P, lo, hi, fixed = P[idx], lo[seg], hi[seg], fixed[seg]
    K = len(P)
    if K <= 2:
        return idx
    # the face between segment k-1 and k (at interior point k): its dimension j, plane, patch
    ilo, ihi = np.maximum(lo[:-1], lo[1:]), np.minimum(hi[:-1], hi[1:])
    thick = ihi - ilo
    j = np.argmin(thick, axis=1)
    rows = np.arange(K - 2)
    other = np.ones((K - 2, d), dtype=bool)
    other[rows, j] = False
    m = np.broadcast_to(np.asarray(margin, dtype=float), (d,))
    # a face: thin in dimension j only, and neither side fixed
    face = (~fixed[:-1] & ~fixed[1:] & np.all(~other | (thick > 2 * m), axis=1)
            & (thick[rows, j] >= 0.0) & (thick[rows, j] <= m[j]))
    plane = P[1:-1][rows, j]
    plo, phi = np.where(other, ilo + m, -np.inf), np.where(other, ihi - m, np.inf)
    # reach[a]: the farthest b <= a + window whose shortcut a -> b passes, for every a at once
    W = min(window, K - 1)
    a = np.arange(K - 1)[:, None]
    Pa = P[:-1]  # the start of each shortcut
    bs = a + 1 + np.arange(W)[None, :]  # (K-1, W) candidate ends
    ks = a + 1 + np.arange(W - 1)[None, :]  # (K-1, W-1) interior points they may cross
    inb, ink = bs < K, ks < K - 1
    # the shortcut to b crosses the points before b (never a fixed segment's end: not a face)
    crossed = ks[:, None, :] < bs[:, :, None]
    bs, ks = np.minimum(bs, K - 1), np.minimum(ks, K - 2)
    D = P[bs] - Pa[:, None, :]  # (K-1, W, d)
    jj = j[ks - 1]  # (K-1, W-1)
    Dj = np.take_along_axis(D, np.broadcast_to(jj[:, None, :], (K - 1, W, W - 1)), axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (plane[ks - 1] - np.take_along_axis(Pa, jj, axis=1))[:, None, :] / Dj  # (K-1, W, W-1)
        X = Pa[:, None, None, :] + t[..., None] * D[:, :, None, :]
    ok = (face[ks - 1][:, None, :] & ink[:, None, :] & np.isfinite(t)
          & np.all((X >= plo[ks - 1][:, None]) & (X <= phi[ks - 1][:, None]), axis=3))
    valid = np.all(ok | ~crossed, axis=2) & inb
    reach = np.arange(1, K) + (W - 1 - np.argmax(valid[:, ::-1], axis=1))
    out = [0]
    at = 0
    while at < K - 1:
        at = int(reach[at])
        out.append(at)
    return idx[np.asarray(out)]
