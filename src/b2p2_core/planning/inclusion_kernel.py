"""Compiled natural extension of all envelope constraints, and the certification loops built on it.

:class:`~.inclusion.Evaluator`'s numpy form evaluates the model as a sequence of operations on
whole batches; on the few boxes of a query (joins, certified segments, point labels) that
sequence costs ~0.7 ms of per-call overhead whatever the batch size. This module runs the same
evaluation box by box in one numba-compiled loop, from a flat description of the model
(:class:`ModelTape`, built once per robot), and certifies segments and shortcuts
(:func:`certify_kernel`, :func:`shortcut_kernel`, wrapped by :mod:`.certify`) on it.

Each interval operation is the one of :mod:`.interval` (same float operations, same outward
rounding: x -/+ (|x| 2^-50 + 2^-1000)); sin and cos are the C library's, whose error the tests
bound against mpmath as they do numpy's. The perimeters are summed left to right; the rounding
bound covers any order, so both forms are enclosures of the same natural extension and agree to
a few ulps (``tests/core/test_planning_inclusion_kernel.py``). A "box" with a NaN, infinite or
inverted bound proves nothing.

numba compiles each loop at its first call and caches it on disk, checking only the file that
defines it: a loop is therefore kept in the file of every compiled function it calls, so that an
edit of any of them recompiles it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from . import interval
from .envelopes import CompiledModel

Arr = NDArray[np.float64]
IArr = NDArray[np.int64]

# numba freezes module globals into the compiled code, and its disk cache checks only this file:
# the rounding constants are written here, and must equal those of the interval module
_REL = 2.0 ** -50
_ABS = 2.0 ** -1000
TRIG_ABS_ERR = 2.0 ** -48
assert (_REL, _ABS, TRIG_ABS_ERR) == (interval._REL, interval._ABS, interval.TRIG_ABS_ERR)
_CUT_REL = 2.0 ** -49  # widening of a cut point of a segment, relative to |p| + |q - p|
_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
_SLACK = 1e-9
PIECE_INNER, PIECE_BAD, PIECE_UNDECIDED = 0, 1, 2
#: first jump of the shortcut search, in waypoints (2-stage robot, 200 smoothed queries: 30
#: certifications a query instead of 38 from 2, the same waypoints)
GALLOP_FIRST = 8


class ModelTape(NamedTuple):
    """A :class:`CompiledModel` as flat arrays (every list as start offsets + values), for the
    compiled loops.

    Links: link 0 is the base (``base_length``), link k >= 1 is column 2k - 1 clipped at 0.
    Pair p = (a, b): its angle is the sum of columns 2a, 2a + 2, ..., 2b - 2."""

    base_length: float
    n_links: int
    n_wheels: int
    pair_a: IArr
    pair_b: IArr
    cross_start: IArr  # (n_cross + 1,): terms of cross ci are term_pair/term_coef[start[ci]:start[ci + 1]]
    term_pair: IArr
    term_coef: IArr
    dist_link_start: IArr  # links of distance di with a non-zero coefficient
    dist_link: IArr
    dist_pair_start: IArr  # pairs (a, b) of those links and their factor 2 c_a c_b
    dist_pair: IArr
    dist_pair_coef: IArr
    env_cons_start: IArr
    env_cons: IArr
    env_edge_start: IArr
    env_edge: IArr
    crossings: IArr  # (n, 4) cross indices

    @classmethod
    def of(cls, model: CompiledModel, base_length: float) -> ModelTape:
        pair_index = {ab: i for i, ab in enumerate(model.pairs)}

        def flat(groups: list[list[int]]) -> tuple[IArr, IArr]:
            start = np.cumsum([0] + [len(g) for g in groups]).astype(np.int64)
            values = np.array([v for g in groups for v in g], dtype=np.int64)
            return start, values

        cross_start, term_pair = flat([[pair_index[a, b] for a, b, _ in terms] for terms in model.cross])
        term_coef = np.array([coef for terms in model.cross for _, _, coef in terms], dtype=np.int64)
        if not set(term_coef.tolist()) <= {-2, -1, 1, 2}:  # the compiled scaling is exact for these only
            raise ValueError("cross-product coefficients outside {-2, -1, 1, 2}")
        links = [[k for k, v in enumerate(c) if v] for c in model.dists]
        dist_link_start, dist_link = flat(links)
        pairs = [[(pair_index[a, b], 2 * c[a] * c[b]) for i, a in enumerate(nz) for b in nz[i + 1:]]
                 if len(nz) > 1 else [] for c, nz in zip(model.dists, links)]
        dist_pair_start, dist_pair = flat([[p for p, _ in g] for g in pairs])
        dist_pair_coef = np.array([k for g in pairs for _, k in g], dtype=np.int64)
        env_cons_start, env_cons = flat([list(e.constraints) for e in model.envelopes])
        env_edge_start, env_edge = flat([list(e.edges) for e in model.envelopes])
        crossings = np.array(model.crossings, dtype=np.int64).reshape(-1, 4)
        return cls(float(base_length), model.n_links, model.n_wheels,
                   np.array([a for a, _ in model.pairs], dtype=np.int64),
                   np.array([b for _, b in model.pairs], dtype=np.int64),
                   cross_start, term_pair, term_coef, dist_link_start, dist_link, dist_pair_start, dist_pair,
                   dist_pair_coef, env_cons_start, env_cons, env_edge_start, env_edge, crossings)

    def evaluate(self, lo: Arr, hi: Arr) -> tuple[NDArray[np.bool_], Arr, Arr, NDArray[np.bool_], NDArray[np.bool_]]:
        """(excluded (N, nH), l_lo, l_hi (N, nH), cross_ok (N,), cross_bad (N,)) on boxes (N, 2n)."""
        return evaluate_boxes(np.ascontiguousarray(lo, dtype=np.float64),
                              np.ascontiguousarray(hi, dtype=np.float64), self)

    def classify(self, lo: Arr, hi: Arr, track_min: float, track_max: float
                 ) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]]:
        """(inner (N,), outer (N,), possible (N, nH)) on boxes (N, 2n), as
        :func:`.inclusion.classify` of :meth:`evaluate` (without its intermediate arrays)."""
        return classify_boxes(np.ascontiguousarray(lo, dtype=np.float64),
                              np.ascontiguousarray(hi, dtype=np.float64), self, float(track_min), float(track_max))


@njit(cache=True, nogil=True, inline="always")
def _down(x: float) -> float:
    return x - (abs(x) * _REL + _ABS)


@njit(cache=True, nogil=True, inline="always")
def _up(x: float) -> float:
    return x + (abs(x) * _REL + _ABS)


@njit(cache=True, nogil=True, inline="always")
def _critical(lo: float, hi: float, offset: float) -> bool:
    k = math.ceil((lo - offset) / _TWO_PI - _SLACK)
    return offset + _TWO_PI * k <= hi + _SLACK * (1.0 + abs(hi))


@njit(cache=True, nogil=True, inline="always")
def _trig(lo: float, hi: float, cosine: bool) -> tuple[float, float]:
    """Hull of sin (or cos) over [lo, hi], as :func:`.interval.sin` / :func:`.interval.cos`."""
    if cosine:
        f1, f2 = math.cos(lo), math.cos(hi)
        at_max, at_min = 0.0, math.pi
    else:
        f1, f2 = math.sin(lo), math.sin(hi)
        at_max, at_min = _HALF_PI, -_HALF_PI
    rlo = min(f1, f2) - TRIG_ABS_ERR
    rhi = max(f1, f2) + TRIG_ABS_ERR
    wide = (hi - lo) >= _TWO_PI
    if wide or _critical(lo, hi, at_max):
        rhi = 1.0
    if wide or _critical(lo, hi, at_min):
        rlo = -1.0
    return max(rlo, -1.0), min(rhi, 1.0)


@njit(cache=True, nogil=True, inline="always")
def _mul(alo: float, ahi: float, blo: float, bhi: float) -> tuple[float, float]:
    p1, p2, p3, p4 = alo * blo, alo * bhi, ahi * blo, ahi * bhi
    return _down(min(min(p1, p2), min(p3, p4))), _up(max(max(p1, p2), max(p3, p4)))


@njit(cache=True, nogil=True, inline="always")
def _scale(lo: float, hi: float, k: int) -> tuple[float, float]:
    m = float(abs(k))
    return (lo * m, hi * m) if k > 0 else (-(hi * m), -(lo * m))


class _Scratch(NamedTuple):
    link_lo: Arr
    link_hi: Arr
    s_lo: Arr
    s_hi: Arr
    c_lo: Arr
    c_hi: Arr
    x_lo: Arr
    x_hi: Arr
    d_lo: Arr
    d_hi: Arr


@njit(cache=True, nogil=True)
def _scratch(t: ModelTape) -> _Scratch:
    n_pairs, n_cross, n_dist = t.pair_a.shape[0], t.cross_start.shape[0] - 1, t.dist_link_start.shape[0] - 1
    return _Scratch(np.empty(t.n_links), np.empty(t.n_links), np.empty(n_pairs), np.empty(n_pairs),
                    np.empty(n_pairs), np.empty(n_pairs), np.empty(n_cross), np.empty(n_cross),
                    np.empty(n_dist), np.empty(n_dist))


@njit(cache=True, nogil=True, inline="always")
def evaluate_box(lo, hi, t: ModelTape, w: _Scratch, excluded, l_lo, l_hi) -> tuple[bool, bool]:
    """One box (lo, hi: (2n,)): fills excluded, l_lo, l_hi (nH,); returns (cross_ok, cross_bad)."""
    link_lo, link_hi, s_lo, s_hi, c_lo, c_hi, x_lo, x_hi, d_lo, d_hi = w
    for k in range(lo.shape[0]):
        if not (math.isfinite(lo[k]) and math.isfinite(hi[k]) and lo[k] <= hi[k]):
            # not a box (NaN, infinite or inverted bounds): nothing is proven on it
            for h in range(excluded.shape[0]):
                excluded[h] = False
                l_lo[h] = -np.inf
                l_hi[h] = np.inf
            return False, False
    link_lo[0] = t.base_length
    link_hi[0] = t.base_length
    for k in range(1, t.n_links):
        link_lo[k] = max(lo[2 * k - 1], 0.0)
        link_hi[k] = hi[2 * k - 1]
    for p in range(t.pair_a.shape[0]):
        a, b = t.pair_a[p], t.pair_b[p]
        plo, phi = lo[2 * a], hi[2 * a]
        for j in range(a + 2, b + 1):
            plo, phi = _down(plo + lo[2 * j - 2]), _up(phi + hi[2 * j - 2])
        prod_lo = max(_down(link_lo[a] * link_lo[b]), 0.0)
        prod_hi = _up(link_hi[a] * link_hi[b])
        sn_lo, sn_hi = _trig(plo, phi, False)
        cs_lo, cs_hi = _trig(plo, phi, True)
        s_lo[p], s_hi[p] = _mul(prod_lo, prod_hi, sn_lo, sn_hi)
        c_lo[p], c_hi[p] = _mul(prod_lo, prod_hi, cs_lo, cs_hi)
    for ci in range(t.cross_start.shape[0] - 1):
        t0, t1 = t.cross_start[ci], t.cross_start[ci + 1]
        if t0 == t1:
            x_lo[ci], x_hi[ci] = 0.0, 0.0
            continue
        alo, ahi = _scale(s_lo[t.term_pair[t0]], s_hi[t.term_pair[t0]], t.term_coef[t0])
        for tt in range(t0 + 1, t1):
            blo, bhi = _scale(s_lo[t.term_pair[tt]], s_hi[t.term_pair[tt]], t.term_coef[tt])
            alo, ahi = _down(alo + blo), _up(ahi + bhi)
        x_lo[ci], x_hi[ci] = alo, ahi
    for di in range(t.dist_link_start.shape[0] - 1):
        k0, k1 = t.dist_link_start[di], t.dist_link_start[di + 1]
        if k1 - k0 == 1:
            d_lo[di], d_hi[di] = link_lo[t.dist_link[k0]], link_hi[t.dist_link[k0]]
            continue
        alo = ahi = 0.0
        for kk in range(k0, k1):
            k = t.dist_link[kk]
            a2, b2 = link_lo[k] * link_lo[k], link_hi[k] * link_hi[k]
            if link_lo[k] <= 0.0 and link_hi[k] >= 0.0:
                sq_lo = 0.0
            else:
                sq_lo = max(_down(min(a2, b2)), 0.0)
            sq_hi = _up(max(a2, b2))
            if kk == k0:
                alo, ahi = sq_lo, sq_hi
            else:
                alo, ahi = _down(alo + sq_lo), _up(ahi + sq_hi)
        for pp in range(t.dist_pair_start[di], t.dist_pair_start[di + 1]):
            blo, bhi = _scale(c_lo[t.dist_pair[pp]], c_hi[t.dist_pair[pp]], t.dist_pair_coef[pp])
            alo, ahi = _down(alo + blo), _up(ahi + bhi)
        d_lo[di] = max(_down(math.sqrt(max(alo, 0.0))), 0.0)
        d_hi[di] = _up(math.sqrt(max(ahi, 0.0)))
    widen_lo = 1.0 - t.n_wheels * 2.0 ** -51
    widen_hi = 1.0 + t.n_wheels * 2.0 ** -51
    for h in range(t.env_cons_start.shape[0] - 1):
        excluded[h] = False
        for cc in range(t.env_cons_start[h], t.env_cons_start[h + 1]):
            if x_hi[t.env_cons[cc]] < 0.0:
                excluded[h] = True
                break
        slo = shi = 0.0
        for ee in range(t.env_edge_start[h], t.env_edge_start[h + 1]):
            slo += d_lo[t.env_edge[ee]]
            shi += d_hi[t.env_edge[ee]]
        l_lo[h] = max(_down(slo * widen_lo), 0.0)
        l_hi[h] = _up(shi * widen_hi)
    ok, bad = True, False
    for r in range(t.crossings.shape[0]):
        i1, i2, i3, i4 = t.crossings[r, 0], t.crossings[r, 1], t.crossings[r, 2], t.crossings[r, 3]
        p1lo, p1hi = _mul(x_lo[i1], x_hi[i1], x_lo[i2], x_hi[i2])
        p2lo, p2hi = _mul(x_lo[i3], x_hi[i3], x_lo[i4], x_hi[i4])
        if not (p1lo >= 0.0 or p2lo >= 0.0):
            ok = False
        if p1hi < 0.0 and p2hi < 0.0:
            bad = True
    return ok, bad


@njit(cache=True, nogil=True)
def evaluate_boxes(lo, hi, t: ModelTape):
    """The natural extension of :meth:`.inclusion.Evaluator.evaluate` (not centred) on boxes (N, 2n)."""
    n = lo.shape[0]
    nh = t.env_cons_start.shape[0] - 1
    excluded = np.zeros((n, nh), dtype=np.bool_)
    l_lo = np.zeros((n, nh))
    l_hi = np.zeros((n, nh))
    cross_ok = np.ones(n, dtype=np.bool_)
    cross_bad = np.zeros(n, dtype=np.bool_)
    w = _scratch(t)
    for i in range(n):
        cross_ok[i], cross_bad[i] = evaluate_box(lo[i], hi[i], t, w, excluded[i], l_lo[i], l_hi[i])
    return excluded, l_lo, l_hi, cross_ok, cross_bad


@njit(cache=True, nogil=True)
def classify_box(excluded, l_lo, l_hi, cross_ok: bool, cross_bad: bool, track_min: float,
                 track_max: float) -> tuple[bool, bool]:
    """(inner, outer) of one evaluated box, as :func:`.inclusion.classify`."""
    inner = cross_ok
    outer = True
    any_possible = False
    for h in range(excluded.shape[0]):
        if excluded[h]:
            continue
        any_possible = True
        if not (l_lo[h] >= track_min and l_hi[h] <= track_max):
            inner = False
        if not (l_hi[h] < track_min or l_lo[h] > track_max):
            outer = False
    return inner and any_possible, outer or cross_bad


@njit(cache=True, nogil=True)
def classify_boxes(lo, hi, t: ModelTape, track_min: float, track_max: float):
    """(inner, outer, possible) of every box (N, 2n): :func:`evaluate_box` and :func:`classify_box`."""
    n = lo.shape[0]
    nh = t.env_cons_start.shape[0] - 1
    inner = np.empty(n, dtype=np.bool_)
    outer = np.empty(n, dtype=np.bool_)
    possible = np.empty((n, nh), dtype=np.bool_)
    w = _scratch(t)
    excluded = np.empty(nh, dtype=np.bool_)
    l_lo = np.empty(nh)
    l_hi = np.empty(nh)
    for i in range(n):
        cross_ok, cross_bad = evaluate_box(lo[i], hi[i], t, w, excluded, l_lo, l_hi)
        inner[i], outer[i] = classify_box(excluded, l_lo, l_hi, cross_ok, cross_bad, track_min, track_max)
        for h in range(nh):
            possible[i, h] = not excluded[h]
    return inner, outer, possible


@njit(cache=True, nogil=True, inline="always")
def piece_box(p, q, t0: float, t1: float, lo, hi) -> None:
    """Fill lo, hi (2n,) with a box holding the exact piece p + [t0, t1] (q - p) of a segment
    (t0, t1 dyadic in [0, 1])."""
    for k in range(p.shape[0]):
        if p[k] == q[k]:  # the segment is constant here: exact, no widening
            lo[k] = hi[k] = p[k]
            continue
        # a cut point p + t (q - p) (three rounded operations) lies within
        # 2^-53 |p| + 3.01 2^-53 |q - p| of the exact one: widen by 4 x that bound
        step = q[k] - p[k]
        a = p[k] if t0 == 0.0 else p[k] + t0 * step
        b = q[k] if t1 == 1.0 else p[k] + t1 * step
        widen = (abs(p[k]) + abs(step)) * _CUT_REL + _ABS
        lo[k] = _down(min(a, b) - widen)
        hi[k] = _up(max(a, b) + widen)


@njit(cache=True, nogil=True, inline="always")
def _cut(t0: float, t1: float, j: int, parts: int) -> tuple[float, float]:
    """Piece j of ``parts`` equal pieces of [t0, t1] (dyadic cuts: exact in binary; the ends kept as they are)."""
    a = t0 if j == 0 else t0 + (t1 - t0) * (j / parts)
    b = t1 if j == parts - 1 else t0 + (t1 - t0) * ((j + 1) / parts)
    return a, b


@njit(cache=True, nogil=True)
def _piece_work(tape: ModelTape, d: int):
    """Work arrays of :func:`_piece_status`: the evaluation's scratch, excluded / l_lo / l_hi (nH,)
    and a piece's box lo / hi (d,)."""
    nh = tape.env_cons_start.shape[0] - 1
    return (_scratch(tape), np.empty(nh, dtype=np.bool_), np.empty(nh), np.empty(nh), np.empty(d),
            np.empty(d))


@njit(cache=True, nogil=True, inline="always")
def _piece_status(p, q, t0: float, t1: float, dom_lo, dom_hi, fixed, track_min: float, track_max: float,
                  tape: ModelTape, w: _Scratch, excluded, l_lo, l_hi, lo, hi, mask) -> int:
    """PIECE_INNER (its possible envelopes or-ed into ``mask``), PIECE_BAD (proven outside the
    band or the domain) or PIECE_UNDECIDED, for the piece p + [t0, t1] (q - p)."""
    inside = True
    outside = False
    piece_box(p, q, t0, t1, lo, hi)
    for k in range(p.shape[0]):
        if fixed[k]:
            if lo[k] < dom_lo[k] or hi[k] > dom_hi[k]:
                inside = False
            if hi[k] < dom_lo[k] or lo[k] > dom_hi[k]:
                outside = True
    cross_ok, cross_bad = evaluate_box(lo, hi, tape, w, excluded, l_lo, l_hi)
    inner, outer = classify_box(excluded, l_lo, l_hi, cross_ok, cross_bad, track_min, track_max)
    if inner and inside:
        for h in range(excluded.shape[0]):
            if not excluded[h]:
                mask[h] = True
        return PIECE_INNER
    if outer or (not inside and outside):
        return PIECE_BAD
    return PIECE_UNDECIDED


@njit(cache=True, nogil=True)
def certify_kernel(p, q, max_depth: int, split: int, groups, enough: int, dom_lo, dom_hi, fixed, track_min: float,
                   track_max: float, tape: ModelTape):
    """(ok (m,), mask (m, nH)) of :func:`.certify.certify_segments`: the pieces of all segments
    refined together, one depth after the other."""
    m, d = p.shape
    nh = tape.env_cons_start.shape[0] - 1
    ok = np.ones(m, dtype=np.bool_)
    mask = np.zeros((m, nh), dtype=np.bool_)
    n_groups = groups.max() + 1 if m else 0
    w, excluded, l_lo, l_hi, lo, hi = _piece_work(tape, d)
    seg = np.arange(m)
    t0 = np.zeros(m)
    t1 = np.ones(m)
    depth = 0
    while seg.size:
        n = seg.size
        und = np.zeros(n, dtype=np.bool_)
        for r in range(n):
            i = seg[r]
            status = _piece_status(p[i], q[i], t0[r], t1[r], dom_lo, dom_hi, fixed, track_min, track_max, tape, w,
                                   excluded, l_lo, l_hi, lo, hi, mask[i])
            if status == PIECE_BAD or (status == PIECE_UNDECIDED and depth == max_depth):
                ok[i] = False
            elif status == PIECE_UNDECIDED:
                und[r] = True
        keep = und.copy()
        for r in range(n):
            keep[r] = keep[r] and ok[seg[r]]
        if enough > 0:
            pending = np.zeros(m, dtype=np.bool_)
            for r in range(n):
                if keep[r]:
                    pending[seg[r]] = True
            done = np.zeros(n_groups, dtype=np.int64)
            for i in range(m):
                if ok[i] and not pending[i]:
                    done[groups[i]] += 1
            for r in range(n):
                if keep[r] and done[groups[seg[r]]] >= enough:
                    ok[seg[r]] = False
                    keep[r] = False
        seg, t0, t1 = seg[keep], t0[keep], t1[keep]
        step = min(split, max_depth - depth)
        depth += step
        parts = 1 << step
        n = seg.size
        nseg = np.empty(n * parts, dtype=np.int64)
        n0 = np.empty(n * parts)
        n1 = np.empty(n * parts)
        for j in range(parts):
            for r in range(n):
                nseg[j * n + r] = seg[r]
                n0[j * n + r], n1[j * n + r] = _cut(t0[r], t1[r], j, parts)
        seg, t0, t1 = nseg, n0, n1
    return ok, mask


@njit(cache=True, nogil=True)
def certify_one(p, q, max_depth: int, split: int, dom_lo, dom_hi, fixed, track_min: float, track_max: float,
                tape: ModelTape, w: _Scratch, excluded, l_lo, l_hi, lo, hi, mask) -> bool:
    """Whether the segment p -> q is certified (the pieces and the cuts of :func:`certify_kernel`),
    its possible envelopes or-ed into ``mask`` (meaningful only if so). Depth first from p,
    given up at the first piece proven bad or undecided at ``max_depth``: a refused segment
    costs a few evaluations, not its whole tree."""
    mask[:] = False
    cut = max(min(split, max_depth), 1)  # the largest cut used: a piece has at most 2**cut - 1 pending siblings
    cap = (max_depth + cut - 1) // cut * ((1 << cut) - 1) + 1
    s0 = np.empty(cap)
    s1 = np.empty(cap)
    sd = np.empty(cap, dtype=np.int64)
    s0[0], s1[0], sd[0] = 0.0, 1.0, 0
    top = 1
    while top:
        top -= 1
        t0, t1, depth = s0[top], s1[top], sd[top]
        status = _piece_status(p, q, t0, t1, dom_lo, dom_hi, fixed, track_min, track_max, tape, w, excluded, l_lo,
                               l_hi, lo, hi, mask)
        if status == PIECE_BAD or (status == PIECE_UNDECIDED and depth == max_depth):
            return False
        if status == PIECE_UNDECIDED:
            step = min(split, max_depth - depth)
            parts = 1 << step
            for j in range(parts - 1, -1, -1):  # pushed last to first: the piece nearest p comes next
                s0[top], s1[top] = _cut(t0, t1, j, parts)
                sd[top] = depth + step
                top += 1
    return True


@njit(cache=True, nogil=True)
def join_kernel(P, cands, box_lo, box_hi, group, max_depth: int, split: int, dom_lo, dom_hi, fixed, track_min: float,
                track_max: float, tape: ModelTape):
    """For each point P[i], its candidate boxes cands[i] (-1: none) tried in order: the first
    whose closest point to P[i] a certified segment reaches (:func:`certify_one`). Points of one
    ``group`` (consecutive) stop at the first of them that reaches a box. Returns the box
    (m,) (-1: none), the closest point (m, d) and the segment's possible envelopes (m, nH)."""
    m, d = P.shape
    nh = tape.env_cons_start.shape[0] - 1
    box = np.full(m, -1, dtype=np.int64)
    end = np.zeros((m, d))
    masks = np.zeros((m, nh), dtype=np.bool_)
    w, excluded, l_lo, l_hi, lo, hi = _piece_work(tape, d)
    done_group = -1
    for i in range(m):
        if i > 0 and group[i] == done_group:
            continue
        for c in cands[i]:
            if c < 0:
                break
            for j in range(d):
                end[i, j] = min(max(P[i, j], box_lo[c, j]), box_hi[c, j])
            if certify_one(P[i], end[i], max_depth, split, dom_lo, dom_hi, fixed, track_min, track_max, tape, w,
                           excluded, l_lo, l_hi, lo, hi, masks[i]):
                box[i] = c
                done_group = group[i]
                break
        if box[i] < 0:
            end[i, :] = 0.0
            masks[i, :] = False
    return box, end, masks


@njit(cache=True, nogil=True)
def shortcut_kernel(P, max_depth: int, dom_lo, dom_hi, fixed, track_min: float, track_max: float, tape: ModelTape):
    """Kept indices and, per kept segment that is a shortcut, its masks (:func:`.certify.certified_shortcuts`)."""
    K, d = P.shape
    nh = tape.env_cons_start.shape[0] - 1
    kept = [0]
    masks = np.zeros((K, nh), dtype=np.bool_)
    w, excluded, l_lo, l_hi, lo, hi = _piece_work(tape, d)
    mask = np.empty(nh, dtype=np.bool_)
    i = 0
    while i < K - 1:
        seg = len(kept) - 1
        best, refused = i + 1, K  # the last certified end (i + 1: the polyline's own segment), the first refused
        ahead = GALLOP_FIRST
        while refused - best > 1:
            # GALLOP_FIRST, 2x, 4x, ... ahead (capped at the last point) while certified, then bisect
            j = min(i + ahead, K - 1) if ahead else (best + refused) // 2
            if certify_one(P[i], P[j], max_depth, 1, dom_lo, dom_hi, fixed, track_min, track_max, tape, w, excluded,
                           l_lo, l_hi, lo, hi, mask):
                best = j
                masks[seg] = mask
                ahead *= 2
            else:
                refused = j
                ahead = 0
        kept.append(best)
        i = best
    return np.array(kept), masks
