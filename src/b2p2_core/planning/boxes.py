"""Operations on arrays of boxes: ``lo``, ``hi`` of shape (n, d), one box per row."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


def halve(lo, hi, k):
    """Cut box ``i`` of (lo, hi) (rows) in two at the middle of dimension ``k[i]``.

    Returns (lo, hi_first, lo_second, hi): the first halves are (lo, hi_first), the second
    halves (lo_second, hi); the inputs are not modified.
    """
    rows = np.arange(lo.shape[0])
    mid = 0.5 * (lo[rows, k] + hi[rows, k])
    h1, l2 = hi.copy(), lo.copy()
    h1[rows, k] = mid
    l2[rows, k] = mid
    return lo, h1, l2, hi


def edge_components(n: int, edges) -> np.ndarray:
    """Connected component (int64 label) of each of ``n`` nodes joined by ``edges`` (m, 2)."""
    edges = np.asarray(edges).reshape(-1, 2)
    adj = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return connected_components(adj, directed=False)[1].astype(np.int64)
