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
from .inclusion_kernel import ModelTape

Arr = NDArray[np.float64]


@dataclass
class BoxEvaluation:
    excluded: NDArray[np.bool_]  # (N, nH)
    l_lo: Arr  # (N, nH) lower bound of L_H
    l_hi: Arr
    cross_ok: NDArray[np.bool_]  # (N,) no link crossing proven (True without forbid_crossing)
    cross_bad: NDArray[np.bool_]  # (N,) a crossing proven on the whole box


class Evaluator:
    """Evaluates all envelopes of one robot on batches of boxes (lo, hi of shape (N, 2n)).

    :meth:`evaluate` runs the compiled loop of :mod:`.inclusion_kernel`; :meth:`crosses` is the
    same natural extension as numpy operations on the whole batch (the mean-value form and the
    per-envelope CSP build on its terms)."""

    def __init__(self, model: CompiledModel, base_length: float, centred: bool = False) -> None:
        self.model = model
        self.base_length = float(base_length)
        self.centred = centred
        self.tape = ModelTape.of(model, self.base_length)

    def _links(self, lo: Arr, hi: Arr) -> list[ia.IBatch]:
        n = lo.shape[0]
        out = [(np.full(n, self.base_length), np.full(n, self.base_length))]
        for k in range(1, self.model.n_links):
            out.append((np.maximum(lo[:, 2 * k - 1], 0.0), hi[:, 2 * k - 1]))
        return out

    def _pairs(self, lo: Arr, hi: Arr, links: list[ia.IBatch]):
        s_terms, c_terms, cos_terms = {}, {}, {}
        for a, b in self.model.pairs:
            psi = (lo[:, 2 * a], hi[:, 2 * a])  # q_{2(a+1)-1}, 0-based column 2a
            for j in range(a + 2, b + 1):
                psi = ia.add(psi, (lo[:, 2 * j - 2], hi[:, 2 * j - 2]))
            prod = ia.mul_nonneg(links[a], links[b])
            cs = ia.cos(psi)
            s_terms[a, b] = ia.mul(prod, ia.sin(psi))
            c_terms[a, b] = ia.mul(prod, cs)
            cos_terms[a, b] = cs
        return s_terms, c_terms, cos_terms

    def _dists(self, links, c_terms) -> list[ia.IBatch]:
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
        return dists

    def crosses(self, lo: Arr, hi: Arr):
        """All unique cross products and distances of the model on the boxes (natural extension)."""
        links = self._links(lo, hi)
        s_terms, c_terms, cos_terms = self._pairs(lo, hi, links)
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
        self._last = (links, s_terms, c_terms, cos_terms)
        return crosses, self._dists(links, c_terms)

    def _dist_spreads(self, lo: Arr, hi: Arr, dists: list[ia.IBatch]):
        """Mean-value form data: for each distance, |d/dx_k| bounds (magnitudes) over the box.

        |V| with V = sum c_a ℓ_a u(Φ_a): d|V|/dℓ_k = c_k <V, u_k> / |V| in [-1, 1];
        d|V|/dθ_j = -cross(P_j, Q_j) / |V| with P_j, Q_j the links before / from joint j."""
        links, s_terms, _c, cos_terms = self._last
        n, d = lo.shape
        out = []
        for di, c in enumerate(self.model.dists):
            nz = [k for k, v in enumerate(c) if v]
            mags = np.zeros((n, d))
            if len(nz) == 1:
                if nz[0] >= 1:
                    mags[:, 2 * nz[0] - 1] = 1.0
                out.append(mags)
                continue
            V = dists[di]
            for k in nz:
                if k == 0:
                    continue
                num = links[k]
                for a in nz:
                    if a == k:
                        continue
                    key = (min(a, k), max(a, k))
                    num = ia.add(num, ia.scale_int(ia.mul(links[a], cos_terms[key]), c[a] * c[k]))
                g = ia.div_pos(num, V)
                mags[:, 2 * k - 1] = np.minimum(np.maximum(np.abs(g[0]), np.abs(g[1])), 1.0)
            for j in range(1, self.model.n_links):
                acc = None
                for a in nz:
                    if a >= j:
                        continue
                    for b in nz:
                        if b < j:
                            continue
                        t = ia.scale_int(s_terms[a, b], c[a] * c[b])
                        acc = t if acc is None else ia.add(acc, t)
                if acc is None:
                    continue
                g = ia.div_pos(acc, V)
                mags[:, 2 * j - 2] = np.maximum(np.abs(g[0]), np.abs(g[1]))
            out.append(mags)
        return out

    def classify(self, lo: Arr, hi: Arr, track_min: float, track_max: float):
        """(inner, outer, possible) of SIVIA over all envelopes on the boxes: :func:`classify` of
        :meth:`evaluate`, in one compiled loop unless the evaluator is centred."""
        if self.centred:
            return classify(self.evaluate(lo, hi), track_min, track_max)
        return self.tape.classify(lo, hi, track_min, track_max)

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
        acc = ia.sum_nonneg([dists[di] for di in env.edges])
        inner &= (acc[0] >= track_min) & (acc[1] <= track_max)
        outer |= (acc[1] < track_min) | (acc[0] > track_max)
        return inner, outer

    def evaluate(self, lo: Arr, hi: Arr, centred: bool | None = None) -> BoxEvaluation:
        """All envelopes on the boxes. ``centred``: perimeters also by the mean-value form
        L(m) + sum_k |dL/dx_k|([q]) r_k around the box centre m (radius r), intersected with the
        natural extension. Measured on the 2-stage robot: +20 % inner boxes for 3 x the cost, so it
        is off by default (``Evaluator.centred``)."""
        if centred is None:
            centred = self.centred
        excluded, l_lo, l_hi, cross_ok, cross_bad = self.tape.evaluate(lo, hi)
        if centred:
            _crosses, dists = self.crosses(lo, hi)
            spreads = self._dist_spreads(lo, hi, dists)
            mid = 0.5 * (lo + hi)
            rad = ia.up(np.maximum(hi - mid, mid - lo))
            links_m = self._links(mid, mid)
            _s, c_m, _cs = self._pairs(mid, mid, links_m)
            dists_m = self._dists(links_m, c_m)
            for h, env in enumerate(self.model.envelopes):
                lm, hm = ia.sum_nonneg([dists_m[di] for di in env.edges])
                g = spreads[env.edges[0]].copy()
                for di in env.edges[1:]:
                    g += spreads[di]
                spread = ia.up(np.sum(ia.up(g * (1.0 + 8 * 2.0 ** -50)) * rad, axis=1) * (1.0 + 8 * 2.0 ** -50))
                l_lo[:, h] = np.maximum(l_lo[:, h], ia.down(lm - spread))
                l_hi[:, h] = np.minimum(l_hi[:, h], ia.up(hm + spread))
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
