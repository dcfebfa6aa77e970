"""Certify straight segments of joint space with the rigorous float inclusion functions.

A segment [p, q] is certified when it is covered by pieces [p + t0 (q - p), p + t1 (q - p)]
whose axis-aligned bounding boxes (widened by a few ulps for the rounding of the piece
end points) are all proven inner by the classification of :mod:`.inclusion`: then every
point of the segment has its hull perimeter in [L_min, L_max] and its hull among the
envelopes not excluded on its piece. Used to connect a start or goal that is not inside an
inner box to a nearby box, and by path smoothing (shortcuts that keep the guarantee).
Angles may be unwrapped (outside the domain) in periodic dimensions; other dimensions must
stay inside the domain.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .inclusion import Evaluator
from .inclusion_kernel import ModelTape, _down, _scratch, _up, classify_box, evaluate_box
from .model import VgstvConfig


def certify_segments(ev: Evaluator, cfg: VgstvConfig, p: NDArray[np.float64], q: NDArray[np.float64],
                     max_depth: int = 4, split: int = 1, groups: NDArray[np.int64] | None = None,
                     enough: int = 0) -> list[NDArray[np.bool_] | None]:
    """For each segment p[i] -> q[i]: the union of possible envelopes (bool (nH,)) or None.

    A piece that is neither proven inner nor proven outside is cut into ``2**split`` equal
    pieces, until pieces of ``2**-max_depth`` of the segment; the pieces of all segments are
    refined together, one depth after the other. ``groups`` (an id per segment) with
    ``enough`` > 0: once ``enough`` segments of a group are certified, the group's undecided
    segments are given up (None) instead of refined."""
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(p, dtype=float)))
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
    m = p.shape[0]
    g = np.zeros(m, dtype=np.int64) if groups is None else np.ascontiguousarray(groups, dtype=np.int64)
    ok, mask = _certify(p, q, int(max_depth), max(int(split), 1), g, int(enough) if groups is not None else 0,
                        cfg.lo, cfg.hi, ~cfg.periodic, float(cfg.track_min), float(cfg.track_max), ev.tape)
    return [mask[i] if ok[i] else None for i in range(m)]  # rows of one array: read them, do not write


def certified_shortcuts(ev: Evaluator, cfg: VgstvConfig, P: NDArray[np.float64], max_depth: int = 3
                        ) -> tuple[NDArray[np.int64], list[NDArray[np.bool_] | None]]:
    """Greedy certified shortcuts of the polyline ``P`` (K, 2n): from each kept waypoint, a far
    later one whose straight segment is certified (pieces down to ``2**-max_depth``): the last
    waypoint if it is, else the farthest of a galloping search (2, 4, 8, ... ahead, then a
    bisection between the last certified and the first refused).

    Returns the kept indices (first and last included) and, for each kept segment, the union of
    its possible envelopes, or None where the segment is the polyline's own (no shortcut)."""
    P = np.ascontiguousarray(P, dtype=float)
    if len(P) <= 2:
        return np.arange(len(P)), [None] * max(len(P) - 1, 0)
    kept, masks, own = _shortcuts(P, int(max_depth), cfg.lo, cfg.hi, ~cfg.periodic, float(cfg.track_min),
                                  float(cfg.track_max), ev.tape)
    return kept, [None if own[i] else masks[i].copy() for i in range(len(kept) - 1)]


@njit(cache=True, nogil=True)
def _shortcuts(P, max_depth: int, dom_lo, dom_hi, fixed, track_min: float, track_max: float, tape: ModelTape):
    K = P.shape[0]
    nh = tape.env_cons_start.shape[0] - 1
    kept = [0]
    masks = np.zeros((K, nh), dtype=np.bool_)
    own = np.ones(K, dtype=np.bool_)
    group = np.zeros(1, dtype=np.int64)
    i = 0
    while i < K - 1:
        seg = len(kept) - 1
        best, refused = i + 1, K  # the last certified end (i + 1: the polyline's own segment), the first refused
        j = K - 1
        gallop = 2
        while refused - best > 1:
            ok, mask = _certify(P[i:i + 1], P[j:j + 1], max_depth, 1, group, 0, dom_lo, dom_hi, fixed,
                                track_min, track_max, tape)
            if ok[0]:
                best = j
                masks[seg] = mask[0]
                own[seg] = False
            else:
                refused = j
            if gallop and i + gallop < refused and i + gallop > best:
                j = i + gallop  # 2, 4, 8, ... ahead while they are certified
                gallop *= 2
            else:
                gallop = 0
                j = (best + refused) // 2  # then bisect
        kept.append(best)
        i = best
    return np.array(kept), masks, own


@njit(cache=True, nogil=True)
def _certify(p, q, max_depth: int, split: int, groups, enough: int, dom_lo, dom_hi, fixed, track_min: float,
             track_max: float, tape: ModelTape):
    """(ok (m,), mask (m, nH)) of :func:`certify_segments`."""
    m, d = p.shape
    nh = tape.env_cons_start.shape[0] - 1
    ok = np.ones(m, dtype=np.bool_)
    mask = np.zeros((m, nh), dtype=np.bool_)
    n_groups = groups.max() + 1 if m else 0
    w = _scratch(tape)
    excluded = np.empty(nh, dtype=np.bool_)
    l_lo = np.empty(nh)
    l_hi = np.empty(nh)
    lo = np.empty(d)
    hi = np.empty(d)
    seg = np.arange(m)
    t0 = np.zeros(m)
    t1 = np.ones(m)
    depth = 0
    while seg.size:
        n = seg.size
        und = np.zeros(n, dtype=np.bool_)
        for r in range(n):
            i = seg[r]
            inside = True
            outside = False
            for k in range(d):
                a = p[i, k] if t0[r] == 0.0 else p[i, k] + t0[r] * (q[i, k] - p[i, k])
                b = q[i, k] if t1[r] == 1.0 else p[i, k] + t1[r] * (q[i, k] - p[i, k])
                if p[i, k] == q[i, k]:  # exact end points need no widening where the segment is constant
                    lo[k] = hi[k] = p[i, k]
                else:
                    lo[k] = _down(_down(_down(min(a, b))))
                    hi[k] = _up(_up(_up(max(a, b))))
                if fixed[k]:
                    if lo[k] < dom_lo[k] or hi[k] > dom_hi[k]:
                        inside = False
                    if hi[k] < dom_lo[k] or lo[k] > dom_hi[k]:
                        outside = True
            cross_ok, cross_bad = evaluate_box(lo, hi, tape, w, excluded, l_lo, l_hi)
            inner, outer = classify_box(excluded, l_lo, l_hi, cross_ok, cross_bad, track_min, track_max)
            inner = inner and inside
            if inner:
                for h in range(nh):
                    if not excluded[h]:
                        mask[i, h] = True
            bad = outer or (not inside and outside)
            if not inner and not bad:
                if depth == max_depth:
                    bad = True
                else:
                    und[r] = True
            if bad:
                ok[i] = False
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
        for j in range(parts):  # dyadic cuts: exact in binary
            for r in range(n):
                nseg[j * n + r] = seg[r]
                n0[j * n + r] = t0[r] if j == 0 else t0[r] + (t1[r] - t0[r]) * (j / parts)
                n1[j * n + r] = t1[r] if j == parts - 1 else t0[r] + (t1[r] - t0[r]) * ((j + 1) / parts)
        seg, t0, t1 = nseg, n0, n1
    return ok, mask
