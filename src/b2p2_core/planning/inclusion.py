"""Inclusion functions of the envelope constraints on batches of boxes (natural extension
of the rotation-invariant form, outward rounded), and the box classification of SIVIA
over all envelopes (Algorithm 2).

Classification of a box [q] (the union semantics of the whole constrained set):
- envelope H is *excluded* on [q] when one of its constraints is proven < 0 on the box
  (then H is the hull nowhere in [q]);
- [q] is *inner* when every envelope not excluded has L_H([q]) inside [L_min, L_max] (and, with
  ``forbid_crossing``, no link pair can cross): at every point of [q] the hull is one of those
  envelopes, so its perimeter is in range. This also proves boxes that straddle the frontier
  between two envelopes (the flat posture between H123 and H132, H1234 -> H124 -> H1243), which
  a pure per-envelope paving cannot, since there neither envelope holds on the whole box;
- [q] is *outer* when every envelope is excluded or has L_H([q]) outside the band (or two
  links are proven to cross);
- otherwise undetermined.
Soundness needs: at every point q some envelope H has E_H(q) >= 0 and L_H(q) = hull perimeter.
That holds for the strict hull (any order containing the extremes when all wheels are collinear).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import interval as ia
from .envelopes import CompiledModel

Arr = NDArray[np.float64]


@dataclass
class BoxEvaluation:
    excluded: NDArray[np.bool_]  # (N, nH)
    l_lo: Arr  # (N, nH) lower bound of L_H
    l_hi: Arr
    cross_ok: NDArray[np.bool_]  # (N,) no link crossing proven (True without forbid_crossing)
    cross_bad: NDArray[np.bool_]  # (N,) a crossing proven on the whole box


class Evaluator:
    """Evaluates all envelopes of one robot on batches of boxes (lo, hi of shape (N, 2n))."""

    def __init__(self, model: CompiledModel, base_length: float) -> None:
        self.model = model
        self.base_length = float(base_length)

    def _links(self, lo: Arr, hi: Arr) -> list[ia.IBatch]:
        n = lo.shape[0]
        out = [(np.full(n, self.base_length), np.full(n, self.base_length))]
        for k in range(1, self.model.n_links):
            out.append((np.maximum(lo[:, 2 * k - 1], 0.0), hi[:, 2 * k - 1]))
        return out

    def _pairs(self, lo: Arr, hi: Arr, links: list[ia.IBatch]):
        s_terms, c_terms = {}, {}
        for a, b in self.model.pairs:
            psi = (lo[:, 2 * a], hi[:, 2 * a])  # q_{2(a+1)-1}, 0-based column 2a
            for j in range(a + 2, b + 1):
                psi = ia.add(psi, (lo[:, 2 * j - 2], hi[:, 2 * j - 2]))
            prod = ia.mul_nonneg(links[a], links[b])
            s_terms[a, b] = ia.mul(prod, ia.sin(psi))
            c_terms[a, b] = ia.mul(prod, ia.cos(psi))
        return s_terms, c_terms

    def crosses(self, lo: Arr, hi: Arr) -> tuple[list[ia.IBatch], list[ia.IBatch]]:
        """All unique cross products and distances of the model on the boxes."""
        links = self._links(lo, hi)
        s_terms, c_terms = self._pairs(lo, hi, links)
        crosses = []
        for terms in self.model.cross:
            acc = None
            for a, b, coef in terms:
                t = ia.scale_int(s_terms[a, b], coef)
                acc = t if acc is None else ia.add(acc, t)
            if acc is None:
                z = np.zeros(lo.shape[0])
                acc = (z, z)
            crosses.append(acc)
        dists = []
        for c in self.model.dists:
            nz = [k for k, v in enumerate(c) if v]
            if len(nz) == 1:
                dists.append(links[nz[0]])
                continue
            acc = None
            for k in nz:
                t = ia.sqr(links[k])
                acc = t if acc is None else ia.add(acc, t)
            for ia_, a in enumerate(nz):
                for b in nz[ia_ + 1:]:
                    acc = ia.add(acc, ia.scale_int(c_terms[a, b], 2 * c[a] * c[b]))
            dists.append(ia.sqrt(acc))
        return crosses, dists

    def envelope_csp(self, lo: Arr, hi: Arr, h: int, track_min: float, track_max: float):
        """The per-envelope CSP (4.28) S_H = {E_H >= 0, L_min <= L_H <= L_max} on boxes:
        (inner, outer) where inner = every constraint of H proven >= 0 and L_H in the band."""
        crosses, dists = self.crosses(lo, hi)
        env = self.model.envelopes[h]
        inner = np.ones(lo.shape[0], dtype=bool)
        outer = np.zeros(lo.shape[0], dtype=bool)
        for ci in env.constraints:
            inner &= crosses[ci][0] >= 0.0
            outer |= crosses[ci][1] < 0.0
        acc = dists[env.edges[0]]
        for di in env.edges[1:]:
            acc = ia.add(acc, dists[di])
        inner &= (acc[0] >= track_min) & (acc[1] <= track_max)
        outer |= (acc[1] < track_min) | (acc[0] > track_max)
        return inner, outer

    def evaluate(self, lo: Arr, hi: Arr) -> BoxEvaluation:
        crosses, dists = self.crosses(lo, hi)
        n, nh = lo.shape[0], len(self.model.envelopes)
        excluded = np.zeros((n, nh), dtype=bool)
        l_lo = np.zeros((n, nh))
        l_hi = np.zeros((n, nh))
        neg = [c[1] < 0.0 for c in crosses]
        for h, env in enumerate(self.model.envelopes):
            ex = np.zeros(n, dtype=bool)
            for ci in env.constraints:
                ex |= neg[ci]
            excluded[:, h] = ex
            acc = dists[env.edges[0]]
            for di in env.edges[1:]:
                acc = ia.add(acc, dists[di])
            l_lo[:, h], l_hi[:, h] = acc
        cross_ok = np.ones(n, dtype=bool)
        cross_bad = np.zeros(n, dtype=bool)
        for i1, i2, i3, i4 in self.model.crossings:
            p1 = ia.mul(crosses[i1], crosses[i2])
            p2 = ia.mul(crosses[i3], crosses[i4])
            cross_ok &= (p1[0] >= 0.0) | (p2[0] >= 0.0)
            cross_bad |= (p1[1] < 0.0) & (p2[1] < 0.0)
        return BoxEvaluation(excluded, l_lo, l_hi, cross_ok, cross_bad)


def classify(ev: BoxEvaluation, track_min: float, track_max: float):
    """(inner, outer, possible) of SIVIA over all envelopes for a BoxEvaluation."""
    excluded, l_lo, l_hi = ev.excluded, ev.l_lo, ev.l_hi
    in_band = (l_lo >= track_min) & (l_hi <= track_max)
    out_band = (l_hi < track_min) | (l_lo > track_max)
    possible = ~excluded
    inner = np.all(excluded | in_band, axis=1) & possible.any(axis=1) & ev.cross_ok
    outer = np.all(excluded | out_band, axis=1) | ev.cross_bad
    return inner, outer, possible
