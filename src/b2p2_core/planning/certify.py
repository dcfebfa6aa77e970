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
from .inclusion_kernel import certify_kernel, first_certified, shortcut_kernel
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
    ok, mask = certify_kernel(p, q, int(max_depth), max(int(split), 1), g, int(enough) if groups is not None else 0,
                              cfg.lo, cfg.hi, ~cfg.periodic, float(cfg.track_min), float(cfg.track_max), ev.tape)
    return [mask[i] if ok[i] else None for i in range(m)]  # rows of one array: read them, do not write


def certify_first(ev: Evaluator, cfg: VgstvConfig, p: NDArray[np.float64], q: NDArray[np.float64],
                  group_start: NDArray[np.int64], max_depth: int = 4, split: int = 1
                  ) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """The first certified segment of each group (segments ``group_start[g]:group_start[g + 1]``
    of p -> q, tried in order): its index, -1 if none, and its possible envelopes (G, nH).

    The pieces are those of :func:`certify_segments`, visited depth first from p; a segment is
    given up at its first piece proven bad or undecided at ``2**-max_depth``, so trying the
    likeliest segments first costs little more than certifying one."""
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(p, dtype=float)))
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
    bounds = np.ascontiguousarray(np.append(group_start, p.shape[0]), dtype=np.int64)
    return first_certified(p, q, bounds, int(max_depth), max(int(split), 1), cfg.lo, cfg.hi, ~cfg.periodic,
                           float(cfg.track_min), float(cfg.track_max), ev.tape)


def certified_shortcuts(ev: Evaluator, cfg: VgstvConfig, P: NDArray[np.float64], max_depth: int = 3
                        ) -> tuple[NDArray[np.int64], list[NDArray[np.bool_] | None]]:
    """Greedy certified shortcuts of the polyline ``P`` (K, 2n): from each kept waypoint, a far
    later one whose straight segment is certified (pieces down to ``2**-max_depth``), the
    farthest a galloping search finds: 8, 16, 32, ... waypoints ahead (capped at the last one)
    while certified, then a bisection between the last certified and the first refused.

    Returns the kept indices (first and last included) and, for each kept segment, the union of
    its possible envelopes, or None where the segment is the polyline's own (no shortcut)."""
    P = np.ascontiguousarray(P, dtype=float)
    if len(P) <= 2:
        return np.arange(len(P)), [None] * max(len(P) - 1, 0)
    kept, masks = shortcut_kernel(P, int(max_depth), cfg.lo, cfg.hi, ~cfg.periodic, float(cfg.track_min),
                                  float(cfg.track_max), ev.tape)
    # a kept segment to the very next waypoint is the polyline's own (no shortcut was certified)
    return kept, [None if b == a + 1 else masks[i] for i, (a, b) in enumerate(zip(kept[:-1], kept[1:]))]
