"""Certify straight segments of joint space with the rigorous float inclusion functions.

A segment [p, q] is certified when it is covered by pieces [p + t0 (q - p), p + t1 (q - p)]
whose axis-aligned bounding boxes (widened by a bound on the rounding of the cut points,
2^-49 (|p| + |q - p|) per coordinate) are all proven inner by the classification of
:mod:`.inclusion`: then every point of the segment has its hull perimeter in [L_min, L_max]
and its hull among the envelopes not excluded on its piece. Used to connect a start or goal that is not inside an
inner box to a nearby box, and by path smoothing (shortcuts that keep the guarantee).
Angles may be unwrapped (outside the domain) in periodic dimensions; other dimensions must
stay inside the domain.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .inclusion import Evaluator
from .inclusion_kernel import certify_kernel, join_kernel, shortcut_kernel
from .model import VgstvConfig

#: the largest cut of a piece, in halvings (2**MAX_SPLIT pieces at once)
MAX_SPLIT = 16


def _depth_split(max_depth: int, split: int) -> tuple[int, int]:
    """(max_depth, split) as ints; ValueError unless max_depth >= 0 and 1 <= split <= MAX_SPLIT
    (the compiled loops do no bounds checks)."""
    max_depth, split = int(max_depth), int(split)
    if max_depth < 0 or not 1 <= split <= MAX_SPLIT:
        raise ValueError(f"need max_depth >= 0 and 1 <= split <= {MAX_SPLIT} (got {max_depth}, {split})")
    return max_depth, split


def _band(ev: Evaluator, cfg: VgstvConfig) -> tuple:
    """The compiled loops' last arguments: the domain, its bounded joints, the band, the model."""
    return cfg.lo, cfg.hi, ~cfg.periodic, float(cfg.track_min), float(cfg.track_max), ev.tape


def certify_segments(ev: Evaluator, cfg: VgstvConfig, p: NDArray[np.float64], q: NDArray[np.float64],
                     max_depth: int = 4, split: int = 1, groups: NDArray[np.int64] | None = None,
                     enough: int = 0) -> list[NDArray[np.bool_] | None]:
    """For each segment p[i] -> q[i]: the union of possible envelopes (bool (nH,)) or None.

    A piece that is neither proven inner nor proven outside is cut into ``2**split`` equal
    pieces, until pieces of ``2**-max_depth`` of the segment; the pieces of all segments are
    refined together, one depth after the other. ``groups`` (an id per segment) with
    ``enough`` > 0: once ``enough`` segments of a group are certified, the group's undecided
    segments are given up (None) instead of refined. ValueError unless max_depth >= 0 and
    1 <= split <= MAX_SPLIT (as in the other functions here)."""
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(p, dtype=float)))
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
    m = p.shape[0]
    g = np.zeros(m, dtype=np.int64) if groups is None else np.ascontiguousarray(groups, dtype=np.int64)
    max_depth, split = _depth_split(max_depth, split)
    ok, mask = certify_kernel(p, q, max_depth, split, g, int(enough) if groups is not None else 0, *_band(ev, cfg))
    return [mask[i] if ok[i] else None for i in range(m)]  # rows of one array: read them, do not write


def certify_to_boxes(ev: Evaluator, cfg: VgstvConfig, P: NDArray[np.float64], cands: NDArray[np.int64],
                     box_lo: NDArray[np.float64], box_hi: NDArray[np.float64], groups: NDArray[np.int64] | None = None,
                     max_depth: int = 4, split: int = 1
                     ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """For each point of ``P`` (m, 2n): the first of its candidate boxes (``cands`` (m, k),
    indices into box_lo/box_hi, -1 after the last) whose closest point a certified segment from
    the point reaches. Returns that box (-1: none), the closest point (m, 2n) and the segment's
    possible envelopes (m, nH). ``groups`` (an id per point, consecutive points sharing one):
    each group stops at the first of its points that reaches a box.

    The pieces are those of :func:`certify_segments`, visited depth first from the point; a
    segment is given up at its first piece proven bad or undecided at ``2**-max_depth``, so
    trying the likeliest boxes first costs little more than certifying one segment."""
    P = np.ascontiguousarray(np.atleast_2d(np.asarray(P, dtype=float)))
    g = np.arange(P.shape[0], dtype=np.int64) if groups is None else np.ascontiguousarray(groups, dtype=np.int64)
    max_depth, split = _depth_split(max_depth, split)
    return join_kernel(P, np.ascontiguousarray(cands, dtype=np.int64), box_lo, box_hi, g, max_depth, split,
                       *_band(ev, cfg))


def certified_shortcuts(ev: Evaluator, cfg: VgstvConfig, P: NDArray[np.float64], max_depth: int = 3
                        ) -> tuple[NDArray[np.int64], NDArray[np.bool_], NDArray[np.bool_]]:
    """Greedy certified shortcuts of the polyline ``P`` (K, 2n): from each kept waypoint, a far
    later one whose straight segment is certified (pieces down to ``2**-max_depth``), the
    farthest a galloping search finds: 8, 16, 32, ... waypoints ahead (capped at the last one)
    while certified, then a bisection between the last certified and the first refused.

    Returns the kept indices (first and last included), for each kept segment the union of its
    possible envelopes (len(kept) - 1, nH), and whether it is a shortcut (False: the polyline's
    own segment, no shortcut certified; its mask row is then meaningless)."""
    P = np.ascontiguousarray(P, dtype=float)
    nh = ev.tape.env_cons_start.shape[0] - 1
    if len(P) <= 2:
        n = max(len(P) - 1, 0)
        return np.arange(len(P)), np.zeros((n, nh), dtype=bool), np.zeros(n, dtype=bool)
    max_depth, _ = _depth_split(max_depth, 1)
    kept, masks = shortcut_kernel(P, max_depth, *_band(ev, cfg))
    # a kept segment to the very next waypoint is the polyline's own (no shortcut was certified)
    return kept, masks[:len(kept) - 1], np.diff(kept) > 1
