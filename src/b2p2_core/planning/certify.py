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
from numpy.typing import NDArray

from . import interval as ia
from .inclusion import Evaluator, classify
from .model import VgstvConfig


def _widen(lo, hi, times: int = 3):
    for _ in range(times):
        lo, hi = ia.down(lo), ia.up(hi)
    return lo, hi


def certify_segments(ev: Evaluator, cfg: VgstvConfig, p: NDArray[np.float64], q: NDArray[np.float64],
                     max_depth: int = 4, split: int = 1, groups: NDArray[np.int64] | None = None,
                     enough: int = 0) -> list[NDArray[np.bool_] | None]:
    """For each segment p[i] -> q[i]: the union of possible envelopes (bool (nH,)) or None.

    A piece that is neither proven inner nor proven outside is cut into ``2**split`` equal
    pieces, until pieces of ``2**-max_depth`` of the segment: ``split`` > 1 evaluates more
    pieces in fewer rounds (an evaluation round costs ~0.7 ms of fixed overhead).
    ``groups`` (an id per segment) with ``enough`` > 0: once ``enough`` segments of a group are
    certified, the group's undecided segments are given up (None) instead of refined."""
    p = np.atleast_2d(np.asarray(p, dtype=float))
    q = np.atleast_2d(np.asarray(q, dtype=float))
    m = p.shape[0]
    nh = len(ev.model.envelopes)
    ok = np.ones(m, dtype=bool)
    mask = np.zeros((m, nh), dtype=bool)
    seg = np.arange(m)
    t0 = np.zeros(m)
    t1 = np.ones(m)
    np_lo, np_hi = cfg.lo, cfg.hi
    fixed = ~cfg.periodic
    depth = 0
    n_groups = int(groups.max()) + 1 if groups is not None and len(groups) else 0
    while True:
        if seg.size == 0:
            break
        a = p[seg] + t0[:, None] * (q[seg] - p[seg])
        b = p[seg] + t1[:, None] * (q[seg] - p[seg])
        a = np.where((t0 == 0)[:, None], p[seg], a)
        b = np.where((t1 == 1)[:, None], q[seg], b)
        lo, hi = _widen(np.minimum(a, b), np.maximum(a, b))
        # exact end points need no widening in dimensions where the segment is constant
        const = p[seg] == q[seg]
        lo = np.where(const, p[seg], lo)
        hi = np.where(const, p[seg], hi)
        in_dom = np.all(~fixed | ((lo >= np_lo) & (hi <= np_hi)), axis=1)
        e = ev.evaluate(lo, hi)
        inner, outer, poss = classify(e, cfg.track_min, cfg.track_max)
        inner &= in_dom
        np.logical_or.at(mask, seg[inner], poss[inner])
        bad = (outer | (~in_dom & np.any(fixed & ((hi < np_lo) | (lo > np_hi)), axis=1)))
        und = ~inner & ~bad
        if depth == max_depth:
            bad = bad | und
            und = np.zeros_like(und)
        ok[seg[bad]] = False
        keep = und & ok[seg]
        if enough and groups is not None and keep.any():
            pending = np.zeros(m, dtype=bool)
            pending[seg[keep]] = True
            done = np.bincount(groups[ok & ~pending], minlength=n_groups) >= enough
            stop = done[groups[seg]] & keep
            ok[seg[stop]] = False
            keep &= ~stop
        seg, t0, t1 = seg[keep], t0[keep], t1[keep]
        step = min(split, max_depth - depth)
        depth += step
        parts = 1 << step
        cut = [t0 + (t1 - t0) * (j / parts) for j in range(1, parts)]  # dyadic: exact in binary
        seg = np.tile(seg, parts)
        t0, t1 = np.concatenate([t0, *cut]), np.concatenate([*cut, t1])
    return [mask[i].copy() if ok[i] else None for i in range(m)]
