"""Certified bridges: straight segments that join the components of a paving's face graph.

The inner boxes of a paving meet their neighbours across faces; where the constrained set
narrows, or where two envelopes meet, the boxes in between stay undetermined at the paving's
precision and the face graph falls apart into thousands of components although the set is
connected (the 2-stage robot at 1/64: 14 589 components, the largest holding 77 % of the inner
volume). A *bridge* joins two inner boxes of different components by the straight segment
between their centres, certified by :func:`.certify.certify_segments`: the pieces of the segment
inside undetermined boxes are bisected until every piece's bounding box is proven inner, which
a thin piece is where the box around it was not.

Search, Borůvka-style: each box outside the largest component takes its ``k`` nearest box
centres (scaled metric, full-turn angles wrapped, scipy's k-d tree; a component with no other
component among them asks again with 2k); the candidate pairs that
cross components are tried nearest first, the nearest one of each current component a round, in
one vectorised certification; certified ones are kept (all of them: an extra bridge is a
shortcut) and merge their components; the next round tries the next candidates of the
components still apart.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from .boxes import edge_components
from .certify import certify_segments
from .inclusion import Evaluator
from .model import VgstvConfig


@dataclass
class Bridges:
    """Certified centre-to-centre segments between inner boxes of different face components."""

    pairs: NDArray[np.int64]  # (B, 2) box indices, i < j
    possible: NDArray[np.bool_]  # (B, nH) envelopes possible along each segment
    tried: int = 0

    @classmethod
    def empty(cls, n_envelopes: int, tried: int = 0) -> Bridges:
        return cls(np.zeros((0, 2), dtype=np.int64), np.zeros((0, n_envelopes), dtype=bool), tried)


def wrap_shift(config: VgstvConfig, centre_a: NDArray[np.float64], centre_b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Multiple of the period to add to ``centre_b`` to bring it nearest to ``centre_a`` in
    every full-turn dimension (zero elsewhere): the unwrapped end of a bridge."""
    period = np.where(config.periodic, config.hi - config.lo, 1.0)
    return np.where(config.periodic, -period * np.round((centre_b - centre_a) / period), 0.0)


def _candidates(tree: cKDTree, x: NDArray[np.float64], comp: NDArray[np.int64], query: NDArray[np.int64],
                k: int, max_k: int = 256) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Pairs (query box, one of its k nearest boxes) in different components; a component
    none of whose boxes has another component among its k nearest asks again with 2k, up to max_k."""
    n = x.shape[0]
    out_a, out_b = [], []
    while query.size:
        kk = min(k + 1, n)
        nb = tree.query(x[query], k=kk, workers=-1)[1].reshape(query.size, kk)
        a = np.repeat(query, kk)
        b = nb.ravel()
        keep = (b < n) & (comp[a] != comp[np.minimum(b, n - 1)])
        out_a.append(a[keep])
        out_b.append(b[keep])
        if kk >= min(max_k, n):
            break
        lonely = np.setdiff1d(np.unique(comp[query]), np.unique(comp[a[keep]]))
        query = query[np.isin(comp[query], lonely)]
        k *= 2
    return np.concatenate(out_a), np.concatenate(out_b)


def bridge_components(config: VgstvConfig, evaluator: Evaluator, lo: NDArray[np.float64], hi: NDArray[np.float64],
                      edges: NDArray[np.int64], *, k: int = 12, max_depth: int = 10, max_rounds: int = 8,
                      deadline: float = math.inf) -> Bridges:
    """Certified bridges between the face components of the inner boxes ``lo``/``hi``
    (model coordinates) whose face graph is ``edges``. No new round starts after ``deadline``
    (``time.perf_counter()`` s): the bridges found so far are kept."""
    n = lo.shape[0]
    nh = len(evaluator.model.envelopes)
    if n < 2:
        return Bridges.empty(nh)
    comp = edge_components(n, edges)
    n_comp = int(comp.max()) + 1
    if n_comp == 1:
        return Bridges.empty(nh)
    centre = 0.5 * (lo + hi)
    x = (centre - config.lo) / (config.hi - config.lo)
    # full turns wrap at 1; other axes get a box of 3 so that no distance wraps there
    tree = cKDTree(np.clip(x, 0.0, np.nextafter(1.0, 0.0)), boxsize=np.where(config.periodic, 1.0, 3.0))
    largest = int(np.argmax(np.bincount(comp, weights=np.prod(hi - lo, axis=1))))
    query = np.flatnonzero(comp != largest)
    a, b = _candidates(tree, x, comp, query, k)
    a, b = np.minimum(a, b), np.maximum(a, b)
    code = np.unique(a * np.int64(n) + b)  # each pair once
    a, b = code // n, code % n
    ca, cb = centre[a], centre[b]
    cb = cb + wrap_shift(config, ca, cb)
    order = np.argsort(np.linalg.norm((cb - ca) / (config.hi - config.lo), axis=1), kind="stable")
    a, b, ca, cb = a[order], b[order], ca[order], cb[order]
    pending = np.ones(a.size, dtype=bool)
    root = np.arange(n_comp)
    found: list[int] = []
    masks: list[NDArray[np.bool_]] = []
    tried = 0
    for _ in range(max_rounds):
        if time.perf_counter() > deadline:
            break
        ra, rb = root[comp[a]], root[comp[b]]
        live = np.flatnonzero(pending & (ra != rb))
        if not live.size:
            break
        # the nearest candidate of each current component (live is sorted by length)
        pick = np.union1d(live[np.unique(ra[live], return_index=True)[1]],
                          live[np.unique(rb[live], return_index=True)[1]])
        pending[pick] = False
        tried += pick.size
        res = certify_segments(evaluator, config, ca[pick], cb[pick], max_depth=max_depth)
        ok = [(int(i), m) for i, m in zip(pick, res) if m is not None]
        if not ok:
            continue
        found.extend(i for i, _ in ok)
        masks.extend(m for _, m in ok)
        f = np.asarray(found)
        root = edge_components(n_comp, np.stack([comp[a[f]], comp[b[f]]], axis=1))
    if not found:
        return Bridges.empty(nh, tried)
    f = np.asarray(found)
    return Bridges(np.stack([a[f], b[f]], axis=1), np.asarray(masks, dtype=bool), tried)
