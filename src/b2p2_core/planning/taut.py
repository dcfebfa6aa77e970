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
from numba import njit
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
    P = np.ascontiguousarray(points, dtype=float)
    K, d = P.shape
    if K <= 2:
        return np.arange(K)
    m = np.ascontiguousarray(np.broadcast_to(np.asarray(margin, dtype=float), (d,)))
    return _pull_taut(P, np.ascontiguousarray(lo, dtype=float), np.ascontiguousarray(hi, dtype=float),
                      np.ascontiguousarray(fixed, dtype=np.bool_), m, int(window))


@njit(cache=True, nogil=True)
def _pull_taut(P, lo, hi, fixed, m, window: int):
    K0, d = P.shape
    # points between two segments of the same box go first (their shortcut stays in the box)
    keep = np.ones(K0, dtype=np.bool_)
    for k in range(1, K0 - 1):
        if not fixed[k - 1] and not fixed[k]:
            same = True
            for j in range(d):
                if lo[k - 1, j] != lo[k, j] or hi[k - 1, j] != hi[k, j]:
                    same = False
                    break
            keep[k] = not same
    idx = np.flatnonzero(keep)
    K = idx.size
    if K <= 2:
        return idx
    Q = P[idx]
    seg = idx[:-1]  # the box of each merged segment: that of its first original segment
    # the face between merged segments k-1 and k (at interior point k): dimension j, plane, patch
    face = np.zeros(K, dtype=np.bool_)
    dim = np.zeros(K, dtype=np.int64)
    plo = np.empty((K, d))
    phi = np.empty((K, d))
    for k in range(1, K - 1):
        s0, s1 = seg[k - 1], seg[k]
        best = 0
        for j in range(d):
            plo[k, j] = max(lo[s0, j], lo[s1, j])
            phi[k, j] = min(hi[s0, j], hi[s1, j])
            if phi[k, j] - plo[k, j] < phi[k, best] - plo[k, best]:
                best = j
        dim[k] = best
        thin = phi[k, best] - plo[k, best]
        ok = not fixed[s0] and not fixed[s1] and 0.0 <= thin <= m[best]
        for j in range(d):
            if j != best:
                if not phi[k, j] - plo[k, j] > 2 * m[j]:
                    ok = False
                plo[k, j] += m[j]
                phi[k, j] -= m[j]
        face[k] = ok
    # from each kept waypoint, the farthest b <= a + window whose shortcut crosses every face
    # between them inside its patch
    out = [0]
    a = 0
    while a < K - 1:
        reach = a + 1
        for b in range(min(a + window, K - 1), a + 1, -1):
            good = True
            for k in range(a + 1, b):
                if not face[k]:
                    good = False
                    break
                j = dim[k]
                den = Q[b, j] - Q[a, j]
                t = (Q[k, j] - Q[a, j]) / den if den != 0.0 else np.inf
                if not np.isfinite(t):
                    good = False
                    break
                for i in range(d):
                    if i == j:
                        continue
                    x = Q[a, i] + t * (Q[b, i] - Q[a, i])
                    if not (plo[k, i] <= x <= phi[k, i]):
                        good = False
                        break
                if not good:
                    break
            if good:
                reach = b
                break
        out.append(reach)
        a = reach
    return idx[np.array(out)]
