"""The box graph of a paving: components, point location and guaranteed paths.

Guaranteed path between adjacent boxes A and B (Fig. 4.22): centre of A -> centre of A ∩ B
(a face patch, in both closed boxes) -> centre of B. Each straight piece lies in one box,
and boxes are convex, so the whole polyline stays in the union of inner boxes, where the
track constraint is proven. The polyline is then pulled taut inside its chain of boxes
(:mod:`.taut`), which keeps every segment in the union of the route's boxes. Edge
weight = length of the polyline through B's centre (Remark 13 uses the distance between
centres, a lower bound of it), measured in the metric that scales every joint by its domain
width (so radians and lengths weigh alike).

Across a wrapped angle (a box on the upper face of a full-turn dimension and one on the lower
face), the path is unwrapped: the next box is shifted by ± 2π, so the joint trajectory stays
continuous; each segment records the shift that brings it back into its box.

Searches (one compiled A*, :func:`_astar_kernel`): every edge weighs at least the distance
between its boxes' centres on the torus of the full-turn joints, so that distance to the nearest
target box is a consistent heuristic and A* returns a shortest path. "dijkstra" searches the
whole graph that way (optimal on the graph). "astar" is hierarchical: boxes are grouped into
clusters (the connected pieces of the graph inside the cells of a dyadic grid, ~16 boxes per
cell; the smallest pieces join a neighbour), a shortest path of the cluster graph (from a table
of all pairs computed with the graph, up to CLUSTER_TABLE_MAX clusters; A* beyond) gives a
corridor of clusters, then a weighted A* (heuristic x CORRIDOR_WEIGHT: a path at most that many times the
corridor's shortest, found settling fewer boxes) runs on the boxes of the corridor, renumbered
cluster by cluster so that they lie together in memory. Like the thesis's A*, it is fast and not
always optimal. On graphs of a few thousand boxes (B2P2) "astar" is the whole-graph search,
quicker there, and optimal.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numba import njit
from numpy.typing import NDArray
from scipy.sparse.csgraph import connected_components

from .bridges import wrap_shift
from .paving import Paving
from .taut import pull_taut

#: "astar" searches the whole graph up to this size (~0.1 µs a box of the graph, measured on the
#: 2-stage robot's 100 582 boxes: 10-15 ms; the hierarchical search costs ~0.4 ms there)
WHOLE_GRAPH_MAX_BOXES = 4096
#: factor of the corridor search's heuristic (2-stage robot, 300 smoothed queries: the corridor
#: search settles half the boxes it does at 1; smoothed length the same, unsmoothed +3 %)
CORRIDOR_WEIGHT = 3.0
#: the cluster graph's shortest paths are tabulated (all pairs: a predecessor table of int16 and a
#: float32 distance table, 6 bytes a pair) up to this many clusters (2-stage robot: 1 477 clusters,
#: 13 MB, ~0.3 s), and searched by A* beyond
CLUSTER_TABLE_MAX = 2048
#: clusters smaller than this join a neighbour (see BoxGraph._merge_small_clusters)
MERGE_CLUSTERS_BELOW = 8
#: margin of the taut polyline's face crossings, a fraction of each joint's domain width
TAUT_MARGIN = 1e-9


@dataclass
class Route:
    """A path through the graph: box sequence and the unwrapped polyline."""

    boxes: list[int]
    points: NDArray[np.float64]  # (K, 2n) waypoints, unwrapped
    segment_masks: NDArray[np.bool_]  # (K-1, nH): envelopes possible along each segment


class _SearchArrays:
    """Work arrays of a graph search, reused by every query: an entry counts only where its
    stamp equals the query's token, so a query touches only the nodes it reaches."""

    def __init__(self, n: int) -> None:
        self.token = 0
        self.dist = np.empty(n)
        self.prev = np.empty(n, dtype=np.int64)
        self.stamp = np.zeros(n, dtype=np.int64)  # token of the query that reached the node
        self.done = np.zeros(n, dtype=np.int64)  # token of the query that settled it (or marked it a target)

    def arrays(self):
        return self.dist, self.prev, self.stamp, self.done, self.token


@njit(cache=True, nogil=True, inline="always")
def _to_targets(x, targets, period) -> float:
    """Lower bound of the distance from node x to the nearest target: the distance between
    their points on the torus of the periodic joints (scaled units; points inside the domain,
    so less than a period apart)."""
    best = np.inf
    for t in targets:
        s = 0.0
        for j in range(x.shape[0]):
            dx = abs(x[j] - t[j])
            if period[j] > 0.0:
                dx = min(dx, period[j] - dx)
            s += dx * dx
        best = min(best, s)
    return np.sqrt(best)


@njit(cache=True, nogil=True, inline="always")
def _sift_down(hk, hv, size: int, i: int, k: float, v: int) -> None:
    """Put (k, v) in the binary min-heap hk/hv[:size] at hole i, moving it down to its place."""
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and hk[c + 1] < hk[c]:
            c += 1
        if hk[c] >= k:
            break
        hk[i], hv[i] = hk[c], hv[c]
        i = c
    hk[i], hv[i] = k, v


@njit(cache=True, nogil=True, inline="always")
def _sift_up(hk, hv, i: int, k: float, v: int) -> None:
    """Put (k, v) in the binary min-heap hk/hv at its new last place i, moving it up to its place."""
    while i > 0:
        par = (i - 1) // 2
        if hk[par] <= k:
            break
        hk[i], hv[i] = hk[par], hv[par]
        i = par
    hk[i], hv[i] = k, v


@njit(cache=True, nogil=True)
def _astar_kernel(indptr, indices, data, point, period, label, allowed, sources, targets, weight: float, dist, prev,
                  stamp, done, token):
    """A* from the sources (distance 0) to the nearest target, over the nodes whose ``label`` is
    ``allowed``: the node path (empty if none). Each node has a ``point`` (scaled units), and
    every edge weighs at least the torus distance between its nodes' points, so that distance
    to the nearest target is a consistent heuristic and the path is a shortest one; with
    ``weight`` > 1 (the heuristic's factor) it is at most ``weight`` times the shortest. A binary
    heap of (distance + weight x heuristic, node) with lazy deletion; ``dist``/``prev`` are valid where
    ``stamp == token``, and ``done`` holds -token for a target not yet settled, token once
    settled."""
    tp = point[targets]
    for t in targets:
        done[t] = -token
    cap = max(64, 2 * sources.shape[0])
    hk = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    size = 0
    for s in sources:
        if allowed[label[s]] and not (stamp[s] == token and dist[s] == 0.0):
            stamp[s] = token
            dist[s] = 0.0
            prev[s] = -1
            hk[size] = weight * _to_targets(point[s], tp, period)
            hv[size] = s
            size += 1
    for i in range(size - 1, -1, -1):  # heapify the sources
        _sift_down(hk, hv, size, i, hk[i], hv[i])
    found = -1
    while size:
        u = hv[0]
        size -= 1
        if size:  # the last entry goes down from the root
            _sift_down(hk, hv, size, 0, hk[size], hv[size])
        if done[u] == token:
            continue
        du = dist[u]
        if done[u] == -token:
            found = u
            break
        done[u] = token
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            if not allowed[label[v]] or done[v] == token:
                continue
            nd = du + data[e]
            if stamp[v] != token or nd < dist[v]:
                stamp[v] = token
                dist[v] = nd
                prev[v] = u
                fv = nd + weight * _to_targets(point[v], tp, period)
                if size == cap:
                    cap *= 2
                    hk2 = np.empty(cap)
                    hv2 = np.empty(cap, dtype=np.int64)
                    hk2[:size] = hk[:size]
                    hv2[:size] = hv[:size]
                    hk, hv = hk2, hv2
                _sift_up(hk, hv, size, fv, v)
                size += 1
    n = 0
    u = found
    while u >= 0:
        n += 1
        u = prev[u]
    path = np.empty(n, dtype=np.int64)
    u = found
    for i in range(n - 1, -1, -1):
        path[i] = u
        u = prev[u]
    return path


@njit(cache=True, nogil=True)
def _all_pairs_kernel(indptr, indices, data):
    """Shortest paths between all pairs of nodes of a CSR graph (n < 32 768), one Dijkstra from
    each node (binary heap, lazy deletion): ``dist[s, t]`` (float32, inf where unreachable) and
    ``pred[s, t]``, the node before t on the path from s (int16, -1 at s and where unreachable).
    Compiled without the GIL, so a service thread keeps answering while it runs."""
    n = indptr.shape[0] - 1
    dist = np.full((n, n), np.inf, dtype=np.float32)
    pred = np.full((n, n), -1, dtype=np.int16)
    d = np.empty(n)
    cap = max(64, int(indptr[n]) + 1)
    hk = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    for s in range(n):
        d[:] = np.inf
        d[s] = 0.0
        hk[0], hv[0] = 0.0, s
        size = 1
        while size:
            u = hv[0]
            du = hk[0]
            size -= 1
            if size:
                _sift_down(hk, hv, size, 0, hk[size], hv[size])
            if du > d[u]:  # a stale entry: u was pushed again nearer, and settled from there
                continue
            for e in range(indptr[u], indptr[u + 1]):
                v = indices[e]
                nd = du + data[e]
                if nd < d[v]:
                    d[v] = nd
                    pred[s, v] = u
                    _sift_up(hk, hv, size, nd, v)  # at most one entry per edge relaxation
                    size += 1
        for t in range(n):
            dist[s, t] = d[t]
    return dist, pred


@njit(cache=True, nogil=True)
def _table_chain(dist, pred, sources, targets):
    """Nodes of a shortest path from one of the sources to one of the targets, target first, read
    from all-pairs tables (``dist[s, t]``, ``pred[s, t]``: the node before t on the path from s);
    the first pair of least distance; empty if none is finite."""
    best, s, t = np.inf, -1, -1
    for a in sources:
        for b in targets:
            if dist[a, b] < best:
                best, s, t = dist[a, b], a, b
    if s < 0:
        return np.zeros(0, dtype=np.int64)
    n = 1
    u = t
    while u != s:
        u = pred[s, u]
        n += 1
    chain = np.empty(n, dtype=np.int64)
    u = t
    for i in range(n):
        chain[i] = u
        u = pred[s, u]
    return chain


@njit(cache=True, nogil=True)
def _locate_kernel(q, dom_lo, scale, lev, sorted_keys, order, lo, hi):
    """Boxes containing q among those of its grid cell (and of the neighbouring cells where q lies
    on a cell border: boxes there may touch it); no box is larger than a cell."""
    d = q.shape[0]
    cell = np.empty(d, dtype=np.int64)
    border = np.zeros(d, dtype=np.bool_)
    for j in range(d):
        n_cells = 1 << lev[j]
        base = (q[j] - dom_lo[j]) * scale[j] * n_cells
        f = np.floor(base)
        cell[j] = min(max(int(f), 0), n_cells - 1)
        border[j] = base - f == 0.0 and base > 0
    found = []
    for combo in range(1 << d):
        key = 0
        skip = False
        for j in range(d):
            c = cell[j]
            if combo >> j & 1:
                if not border[j]:
                    skip = True
                    break
                c = int((q[j] - dom_lo[j]) * scale[j] * (1 << lev[j])) - 1
            key = key * (1 << lev[j]) + c
        if skip:
            continue
        a = np.searchsorted(sorted_keys, key, side="left")
        z = np.searchsorted(sorted_keys, key, side="right")
        for r in range(a, z):
            found.append(order[r])
    out = []
    for b in found:
        inside = True
        for j in range(d):
            if not (lo[b, j] <= q[j] <= hi[b, j]):
                inside = False
                break
        if inside:
            out.append(b)
    return np.unique(np.array(out, dtype=np.int64))


@njit(cache=True, nogil=True, inline="always")
def _box_distance2(q, lo, hi, r) -> float:
    """Squared distance from q to the closed box r of ``lo``/``hi`` (all in scaled units)."""
    s = 0.0
    for j in range(q.shape[0]):
        x = min(max(q[j], lo[r, j]), hi[r, j]) - q[j]
        s += x * x
    return s


@njit(cache=True, nogil=True)
def _nearest_boxes(Q, k: int, c_lo, c_hi, c_start, lo, hi, order):
    """For each point of ``Q`` (scaled units), the k boxes closest to it (distance to the closed
    box), nearest first, ties lower box first: (m, k), -1 after the last where there are fewer.
    The boxes lie cluster by cluster (cluster c: rows ``c_start[c]:c_start[c + 1]`` of ``lo``/``hi``,
    box ids ``order``), and the distance to a cluster's bounding box (``c_lo``/``c_hi``) bounds
    those of its boxes: the nearest clusters are scanned until k boxes are found, then every
    cluster whose bound does not exceed the k-th distance."""
    nc = c_lo.shape[0]
    out = np.full((Q.shape[0], k), -1, dtype=np.int64)
    bound = np.empty(nc)
    seen = np.zeros(nc, dtype=np.bool_)
    best_d = np.empty(k)
    best_b = np.empty(k, dtype=np.int64)
    for i in range(Q.shape[0]):
        q = Q[i]
        for c in range(nc):
            bound[c] = _box_distance2(q, c_lo, c_hi, c)
        best_d[:] = np.inf
        best_b[:] = -1
        seen[:] = False
        found = 0
        while found < k:  # seed: the nearest clusters, until they hold k boxes
            c = -1
            for u in range(nc):
                if not seen[u] and (c < 0 or bound[u] < bound[c]):
                    c = u
            if c < 0:
                break
            seen[c] = True
            found += c_start[c + 1] - c_start[c]
            _scan_cluster(q, c, c_start, lo, hi, order, best_d, best_b)
        for c in range(nc):
            if not seen[c] and not bound[c] > best_d[k - 1]:
                _scan_cluster(q, c, c_start, lo, hi, order, best_d, best_b)
        out[i] = best_b
    return out


@njit(cache=True, nogil=True, inline="always")
def _scan_cluster(q, c: int, c_start, lo, hi, order, best_d, best_b) -> None:
    """Merge the boxes of cluster c into the sorted k best (distance², box) of q."""
    k = best_d.shape[0]
    for r in range(c_start[c], c_start[c + 1]):
        d = _box_distance2(q, lo, hi, r)
        b = order[r]
        if d > best_d[k - 1] or (d == best_d[k - 1] and b >= best_b[k - 1] >= 0):
            continue
        at = k - 1
        while at > 0 and (best_d[at - 1] > d or (best_d[at - 1] == d and best_b[at - 1] > b)):
            best_d[at] = best_d[at - 1]
            best_b[at] = best_b[at - 1]
            at -= 1
        best_d[at] = d
        best_b[at] = b


@njit(cache=True, nogil=True)
def _route_chain(bx, indptr, indices, eid_csr, n_face_edges: int, edge_shift, edge_mid, edge_mid_rev, centre, lo, hi,
                 possible, bridge_possible, start, has_start: bool, goal, has_goal: bool):
    """The unpulled polyline of :meth:`BoxGraph.route` through the boxes ``bx``, repeated points
    dropped: (points (K, d), box of each segment lo/hi (K-1, d) in the points' frame, fixed
    (bridge) segments (K-1,), possible envelopes of each segment (K-1, nH))."""
    d = lo.shape[1]
    nh = possible.shape[1]
    k = bx.shape[0] - 1
    # frame (cumulated shift) of each box, waypoint of each edge in the frame of its first box
    offset = np.zeros((k + 1, d))
    mid = np.empty((max(k, 0), d))
    bridge = np.empty(max(k, 0), dtype=np.int64)
    for i in range(k):
        u, v = bx[i], bx[i + 1]
        a, b = indptr[u], indptr[u + 1]  # the columns of row u are sorted: binary search for v
        while a < b:
            c = (a + b) // 2
            if indices[c] < v:
                a = c + 1
            else:
                b = c
        if a == indptr[u + 1] or indices[a] != v:
            raise ValueError("route: consecutive boxes of the sequence are not adjacent")
        eid = eid_csr[a]
        e = eid if eid >= 0 else -1 - eid
        for j in range(d):
            sh = edge_shift[e, j] if eid >= 0 else -edge_shift[e, j]
            offset[i + 1, j] = offset[i, j] + sh
            mid[i, j] = (edge_mid[e, j] if eid >= 0 else edge_mid_rev[e, j]) + offset[i, j]
        bridge[i] = e - n_face_edges
    # points, and for each segment its box (-1: a bridge) and that box's frame
    n_pts = 1 if k == 0 else 2 * k + 1
    tail_centre = k > 0 and has_goal and bridge[k - 1] >= 0  # a bridge ends at the centre, then on to the goal
    if tail_centre:
        n_pts += 1
    if k == 0 and has_goal:
        n_pts += 1
    pts = np.empty((n_pts, d))
    sbox = np.empty(n_pts - 1, dtype=np.int64)
    sframe = np.empty(n_pts - 1, dtype=np.int64)
    for j in range(d):
        pts[0, j] = start[j] if has_start else centre[bx[0], j]
    if k == 0:
        if has_goal:
            pts[1] = goal
            sbox[0], sframe[0] = bx[0], 0
    else:
        for i in range(k):
            pts[2 * i + 1] = mid[i]
            if i < k - 1:
                for j in range(d):
                    pts[2 * i + 2, j] = centre[bx[i + 1], j] + offset[i + 1, j]
        sbox[0], sframe[0] = bx[0], 0
        for i in range(1, k + 1):
            sbox[2 * i - 1], sframe[2 * i - 1] = bx[i], i
        for i in range(1, k):
            sbox[2 * i], sframe[2 * i] = bx[i], i
        at = 2 * k
        if tail_centre:
            for j in range(d):
                pts[at, j] = centre[bx[k], j] + offset[k, j]
            sbox[at], sframe[at] = bx[k], k
            at += 1
        for j in range(d):
            pts[at, j] = (goal[j] if has_goal else centre[bx[k], j]) + offset[k, j]
    smask = np.empty((n_pts - 1, nh), dtype=np.bool_)
    for r in range(n_pts - 1):
        smask[r] = possible[sbox[r]]
    for i in range(k):
        if bridge[i] >= 0:
            sbox[2 * i + 1] = -1
            smask[2 * i + 1] = bridge_possible[bridge[i]]
    # repeated points (a start on a face centre, ...) go with the segment that ends at them
    keep = np.ones(n_pts, dtype=np.bool_)
    for r in range(1, n_pts):
        same = True
        for j in range(d):
            if pts[r, j] != pts[r - 1, j]:
                same = False
                break
        keep[r] = not same
    idx = np.flatnonzero(keep)
    m = idx.size - 1
    seg_lo = np.empty((m, d))
    seg_hi = np.empty((m, d))
    fixed = np.empty(m, dtype=np.bool_)
    seg_masks = np.empty((m, nh), dtype=np.bool_)
    for r in range(m):
        sg = idx[r + 1] - 1  # the segment ending at each kept point (the dropped ones have length 0)
        b = sbox[sg]
        fixed[r] = b < 0
        box = 0 if b < 0 else b
        for j in range(d):
            seg_lo[r, j] = lo[box, j] + offset[sframe[sg], j]
            seg_hi[r, j] = hi[box, j] + offset[sframe[sg], j]
        seg_masks[r] = smask[sg]
    out = np.empty((idx.size, d))
    for r in range(idx.size):
        out[r] = pts[idx[r]]
    return out, seg_lo, seg_hi, fixed, seg_masks


class BoxGraph:
    """CSR adjacency of the inner boxes of a paving, with components and a cluster index."""

    def __init__(self, paving: Paving, cluster_size: int = 16) -> None:
        self.paving = paving
        cfg = paving.config
        self.lo, self.hi = paving.lo, paving.hi
        self.centre = 0.5 * (self.lo + self.hi)
        self.width = cfg.hi - cfg.lo
        self.scale = 1.0 / self.width
        self.periodic = cfg.periodic
        self.period = np.where(self.periodic, self.width, 0.0)
        self._taut_margin = TAUT_MARGIN * self.width
        n = paving.size
        face, bridges = paving.edges, paving.bridges
        e = np.concatenate([face, bridges]) if bridges.size else face
        self.n = n
        self.n_face_edges = nf = face.shape[0]
        # edge geometry: shift of b relative to a, and the waypoint between the two centres
        a, b = e[:, 0], e[:, 1]
        shift = np.concatenate([self._shift(a[:nf], b[:nf]),
                                wrap_shift(cfg, self.centre[a[nf:]], self.centre[b[nf:]])])
        blo, bhi = self.lo[b] + shift, self.hi[b] + shift
        ilo = np.maximum(self.lo[a], blo)
        ihi = np.minimum(self.hi[a], bhi)
        # a face edge passes through the centre of the shared face patch; a bridge is the certified
        # segment between the two centres, entered at the centre of the box it leaves
        mid = np.concatenate([0.5 * (ilo[:nf] + ihi[:nf]), self.centre[a[nf:]]])
        w = (np.linalg.norm((mid - self.centre[a]) * self.scale, axis=1)
             + np.linalg.norm((self.centre[b] + shift - mid) * self.scale, axis=1))
        w = np.maximum(w, 1e-12)
        self.edge_shift = shift
        self.edge_mid = mid  # in the frame of a, for a -> b
        self.edge_mid_rev = np.concatenate([mid[:nf] - shift[:nf], self.centre[b[nf:]]])  # frame of b, b -> a
        self.bridge_possible = paving.bridge_possible
        rows = np.concatenate([a, b])
        cols = np.concatenate([b, a])
        eid = np.concatenate([np.arange(e.shape[0]), -1 - np.arange(e.shape[0])])
        order = np.lexsort((cols, rows))
        rows_s, cols_s = rows[order], cols[order]
        indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(rows_s, minlength=n), out=indptr[1:])
        self.csr = sp.csr_matrix((np.concatenate([w, w])[order], cols_s, indptr), shape=(n, n))
        # edge id per CSR entry (negative: reversed direction)
        self._eid_csr = eid[order]
        self.n_components, self.component = connected_components(self.csr, directed=False)
        self.component_sizes = np.bincount(self.component, minlength=self.n_components)
        self._build_clusters(cluster_size)

    # -- geometry helpers
    def _shift(self, a, b) -> NDArray[np.float64]:
        """Shift to add to box b so that it touches box a (multiples of the period)."""
        if not self.periodic.any():
            return np.zeros((len(a), self.lo.shape[1]))
        lo, hi = self.paving.config.lo, self.paving.config.hi
        up = self.periodic & (self.hi[a] == hi) & (self.lo[b] == lo) & (self.lo[a] >= self.hi[b])
        down = self.periodic & (self.lo[a] == lo) & (self.hi[b] == hi) & (self.lo[b] >= self.hi[a])
        return np.where(up, self.period, 0.0) - np.where(down, self.period, 0.0)

    def _build_clusters(self, cluster_size: int) -> None:
        n = self.n
        self._search_lock = threading.Lock()  # the searches' work arrays are shared by the queries
        self._scaled_period = self.period * self.scale
        self._boxes_search = _SearchArrays(n)
        if n == 0:
            self.cluster = np.zeros(0, dtype=np.int64)
            self.n_clusters = 0
            return
        d = self.lo.shape[1]
        cuts = np.log2(self.width / (self.hi - self.lo)).round().astype(np.int64)
        bits = max(0, int(np.ceil(np.log2(max(n / cluster_size, 1.0)))))
        lev = np.array([bits // d + (1 if j < bits % d else 0) for j in range(d)], dtype=np.int64)
        lev = np.minimum(cuts.min(axis=0), lev)  # no finer than the coarsest box (a dyadic box lies in one cell)
        key = self._cell_keys(lev)
        coo = self.csr.tocoo()
        same = key[coo.row] == key[coo.col]
        intra = sp.csr_matrix((np.ones(int(same.sum())), (coo.row[same], coo.col[same])), shape=(n, n))
        nc, lab = connected_components(intra, directed=False)
        nc, lab = self._merge_small_clusters(nc, lab, coo.row, coo.col)
        same = lab[coo.row] == lab[coo.col]
        self.cluster = lab
        # the box search runs on the boxes renumbered cluster by cluster: a corridor's boxes are
        # then contiguous in memory
        self._search_order = np.argsort(lab, kind="stable")
        self._search_rank = np.empty(n, dtype=np.int64)
        self._search_rank[self._search_order] = np.arange(n)
        self._search_csr = self.csr[self._search_order][:, self._search_order].tocsr()
        self._search_csr.sort_indices()
        self._search_centre = self.centre[self._search_order] * self.scale
        self._search_cluster = lab[self._search_order].astype(np.int64)
        # :meth:`nearest`: the scaled boxes in that order, each cluster's rows and bounding box
        lo_s, hi_s = self.lo[self._search_order] * self.scale, self.hi[self._search_order] * self.scale
        c_start = np.searchsorted(self._search_cluster, np.arange(nc + 1))
        c_lo = np.minimum.reduceat(lo_s, c_start[:-1], axis=0)
        c_hi = np.maximum.reduceat(hi_s, c_start[:-1], axis=0)
        self._nearest_index = (c_lo, c_hi, c_start, lo_s, hi_s, self._search_order)
        self.n_clusters = nc
        cnt = np.bincount(lab, minlength=nc)
        self.cluster_centre = np.zeros((nc, d))
        np.add.at(self.cluster_centre, lab, self.centre)
        self.cluster_centre /= np.maximum(cnt, 1)[:, None]
        cross_ = ~same
        cu, cv = lab[coo.row[cross_]], lab[coo.col[cross_]]
        if cu.size:
            dist = np.linalg.norm((self.cluster_centre[cu] - self.cluster_centre[cv]) * self.scale, axis=1)
            self.cluster_csr = sp.csr_matrix((dist, (cu, cv)), shape=(nc, nc))
            self.cluster_csr.sum_duplicates()
            # duplicates summed: recompute distances
            cc = self.cluster_csr.tocoo()
            self.cluster_csr = sp.csr_matrix(
                (np.maximum(np.linalg.norm((self.cluster_centre[cc.row] - self.cluster_centre[cc.col]) * self.scale,
                                           axis=1), 1e-12), (cc.row, cc.col)), shape=(nc, nc))
        else:
            self.cluster_csr = sp.csr_matrix((nc, nc))
        self._scaled_cluster_centre = self.cluster_centre * self.scale
        self._cluster_ids = np.arange(nc, dtype=np.int64)
        self._all_clusters = np.ones(nc, dtype=np.bool_)
        self._cluster_search = _SearchArrays(nc)
        self._cluster_dist, self._cluster_pred = self._cluster_table()
        # point location: coarse grid cell -> boxes whose extent covers the cell
        self._loc_lev = lev
        self._loc_order = np.argsort(key, kind="stable")
        self._loc_sorted = key[self._loc_order]

    def _cluster_table(self) -> tuple[NDArray[np.float32] | None, NDArray[np.int16] | None]:
        """All-pairs shortest paths of the cluster graph (distance, predecessor) when the corridor
        search is used (more than WHOLE_GRAPH_MAX_BOXES boxes) and the clusters are at most
        CLUSTER_TABLE_MAX; (None, None) otherwise."""
        if self.n <= WHOLE_GRAPH_MAX_BOXES or not 0 < self.n_clusters <= CLUSTER_TABLE_MAX:
            return None, None
        c = self.cluster_csr
        return _all_pairs_kernel(c.indptr, c.indices, c.data)

    def _cluster_chain(self, cs: NDArray[np.int64], ct: NDArray[np.int64]) -> NDArray[np.int64]:
        """Clusters of a shortest path of the cluster graph from one of ``cs`` to one of ``ct``
        (empty if none): from the table, else by A*."""
        if self._cluster_dist is None:
            return self._cluster_astar(cs, ct)
        return _table_chain(self._cluster_dist, self._cluster_pred, cs, ct)

    def _cluster_astar(self, cs: NDArray[np.int64], ct: NDArray[np.int64]) -> NDArray[np.int64]:
        """:meth:`_cluster_chain` by A* on the cluster graph."""
        with self._search_lock:
            self._cluster_search.token += 1
            return _astar_kernel(self.cluster_csr.indptr, self.cluster_csr.indices, self.cluster_csr.data,
                                 self._scaled_cluster_centre, self._scaled_period, self._cluster_ids,
                                 self._all_clusters, cs, ct, 1.0, *self._cluster_search.arrays())

    def _cell_keys(self, lev: NDArray[np.int64]) -> NDArray[np.int64]:
        """Key of the cell of each box centre in the grid of 2**lev[j] cells along joint j."""
        cell = np.floor((self.centre - self.paving.config.lo) * self.scale * (1 << lev)).astype(np.int64)
        cell = np.minimum(cell, (1 << lev) - 1)
        key = np.zeros(self.n, dtype=np.int64)
        for j in range(lev.shape[0]):
            key = key * (1 << int(lev[j])) + cell[:, j]
        return key

    @staticmethod
    def _merge_small_clusters(nc: int, lab: NDArray[np.int64], rows: NDArray[np.int64], cols: NDArray[np.int64],
                              rounds: int = 2) -> tuple[int, NDArray[np.int64]]:
        """Clusters of fewer than MERGE_CLUSTERS_BELOW boxes (the fragments where the set meets the
        cells' borders) join their largest neighbouring cluster, ``rounds`` times: fewer nodes for
        the cluster search, whose cost grows with their number; each cluster stays connected."""
        for _ in range(rounds):
            cnt = np.bincount(lab, minlength=nc)
            cu, cv = lab[rows], lab[cols]
            m = (cu != cv) & (cnt[cu] < MERGE_CLUSTERS_BELOW)
            if not m.any():
                break
            order = np.lexsort((-cnt[cv[m]], cu[m]))
            cu, cv = cu[m][order], cv[m][order]
            first = np.concatenate([[True], cu[1:] != cu[:-1]])
            src, dst = cu[first], cv[first]
            merge = sp.csr_matrix((np.ones(src.size), (src, dst)), shape=(nc, nc))
            nc, relabel = connected_components(merge, directed=False)
            lab = relabel[lab]
        return nc, lab

    # -- queries
    def locate(self, q: NDArray[np.float64]) -> NDArray[np.int64]:
        """Inner boxes (closed) that contain the point q (model coordinates, inside the domain),
        in increasing order."""
        cfg = self.paving.config
        return _locate_kernel(np.ascontiguousarray(q, dtype=float), cfg.lo, self.scale, self._loc_lev,
                              self._loc_sorted, self._loc_order, self.lo, self.hi)

    def nearest(self, q: NDArray[np.float64], k: int = 8) -> NDArray[np.int64]:
        """The k inner boxes closest to q (scaled metric, distance to the closed box; no wrap of
        the full-turn joints), nearest first, ties lower index first."""
        row = self.nearest_many(np.atleast_2d(q), k)[0]
        return row[row >= 0]

    def nearest_many(self, Q: NDArray[np.float64], k: int = 8) -> NDArray[np.int64]:
        """:meth:`nearest` of each point of ``Q``: (m, min(k, n))."""
        k = min(k, self.n)
        Q = np.atleast_2d(np.asarray(Q, dtype=float)) * self.scale
        if k == 0:
            return np.zeros((len(Q), 0), dtype=np.int64)
        return _nearest_boxes(Q, k, *self._nearest_index)

    def shortest(self, sources: list[int], targets: list[int], algorithm: str = "astar") -> list[int] | None:
        """Box sequence from one of the sources to one of the targets, or None."""
        # small graphs: the whole-graph search is quicker than the hierarchical one, and optimal
        if algorithm == "dijkstra" or (algorithm == "astar" and self.n <= WHOLE_GRAPH_MAX_BOXES):
            return self._search(sources, targets)
        return self._hierarchical(sources, targets)

    def _search(self, sources, targets, allowed: NDArray[np.bool_] | None = None, weight: float = 1.0
                ) -> list[int] | None:
        """Shortest path on the box graph from the sources to the nearest target, through the
        boxes of the ``allowed`` clusters only (default: all); an A* search, as optimal, or with
        ``weight`` > 1 (the heuristic's factor) a path at most ``weight`` times the shortest."""
        if allowed is None:
            allowed = np.ones(max(self.n_clusters, 1), dtype=np.bool_)
        with self._search_lock:
            self._boxes_search.token += 1
            path = _astar_kernel(self._search_csr.indptr, self._search_csr.indices, self._search_csr.data,
                                 self._search_centre, self._scaled_period, self._search_cluster, allowed,
                                 self._search_rank[np.asarray(sources, dtype=np.int64)],
                                 self._search_rank[np.asarray(targets, dtype=np.int64)], weight,
                                 *self._boxes_search.arrays())
        return self._search_order[path].tolist() if path.size else None

    def _hierarchical(self, sources, targets) -> list[int] | None:
        """A shortest path of the cluster graph (from every source cluster at once) for the corridor
        of clusters, then a weighted A* on the boxes of the corridor (and of the end clusters)."""
        cl = self.cluster
        s_set, t_set = {int(cl[b]) for b in sources}, {int(cl[b]) for b in targets}
        cs, ct = np.array(sorted(s_set), dtype=np.int64), np.array(sorted(t_set), dtype=np.int64)
        common = s_set & t_set
        if common:
            chain = np.array([min(common)], dtype=np.int64)
        else:
            chain = self._cluster_chain(cs, ct)
            if not chain.size:
                return None
        allowed = np.zeros(self.n_clusters, dtype=np.bool_)
        allowed[chain] = True
        allowed[cs] = True
        allowed[ct] = True
        path = self._search(sources, targets, allowed, CORRIDOR_WEIGHT)
        if path is None:  # the corridor's clusters did not join them: search the full graph
            path = self._search(sources, targets)
        return path

    def route(self, boxes: list[int], start: NDArray[np.float64] | None = None,
              goal: NDArray[np.float64] | None = None) -> Route:
        """Polyline start -> (A∩B centre) -> B centre -> (B∩C centre) -> ... -> goal through the box
        sequence (each piece in one closed box; across a bridge, A centre -> B centre, the certified
        segment), pulled taut in the boxes (:func:`.taut.pull_taut`)."""
        bx = np.asarray(boxes, dtype=np.int64)
        d = self.lo.shape[1]
        none = np.zeros(d)
        csr = self.csr
        P, seg_lo, seg_hi, fixed, seg_masks = _route_chain(
            bx, csr.indptr, csr.indices, self._eid_csr, self.n_face_edges, self.edge_shift, self.edge_mid,
            self.edge_mid_rev, self.centre, self.lo, self.hi, self.paving.possible, self.bridge_possible,
            none if start is None else np.asarray(start, dtype=float), start is not None,
            none if goal is None else np.asarray(goal, dtype=float), goal is not None)
        if len(P) > 1:
            kept = pull_taut(P, seg_lo, seg_hi, fixed, self._taut_margin)
            sm = np.logical_or.reduceat(seg_masks, kept[:-1], axis=0)
            P = P[kept]
        else:
            sm = seg_masks[:0]
        return Route(list(boxes), P, sm)
