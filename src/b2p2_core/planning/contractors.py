"""Forward-backward (HC4-revise) contractors of one envelope's CSP (4.28, Algorithms 15-19),
vectorised over batches of boxes with outward rounding, and the per-envelope paving of
Algorithm 3 (contract with the outer and the inner contractor, bisect what is left).

Each constraint is a tree following the thesis's chain, written in the rotation-invariant
form of :mod:`.envelopes`:

* cross product (G_H, J_H, G+_H): c = sum_t coef_t * (ℓ_a ℓ_b) * sin(psi_t), with
  psi_t = q_{2a+1} + ... + q_{2b-1} (the joints between the two links) and ℓ_0 = B;
* perimeter: L_H = sum_e d_e, d_e = sqrt(A_e),
  A_e = sum_k ℓ_k^2 + sum_{a<b} 2 c_a c_b (ℓ_a ℓ_b) cos(psi_ab) (or d_e = ℓ_k for one link).

HC4-revise: a forward pass evaluates every node with the outward-rounded operations of
:mod:`.interval`; the root is intersected with the target interval; the backward pass projects
each node onto its children (x + y = z -> x in z - y; x y = z -> x in z / y when 0 is not in y;
sqrt(x) = z -> x in z^2; x^2 = z -> x in sqrt(z) for x >= 0; sin / cos -> the branch of asin /
acos when the argument lies in one monotone branch, else no contraction). Every projection is
an outward-rounded superset of the exact one, and intersections use fmax / fmin (a NaN bound
never contracts), so no solution of the constraint is ever removed.

* ``outer``: contraction onto S_H = {every constraint of H >= 0, L_min <= L_H <= L_max}: each
  constraint revised in turn, ``iterations`` sweeps.
* ``inner``: contraction onto the closure of the complement, the union of {c_i <= 0},
  {L_H <= L_min}, {L_H >= L_max}: the hull of the contractions onto each part. A point the inner
  contractor removes has every c_i > 0 and L_min < L_H < L_max: it is in S_H.

asin / acos come from numpy (libm); as for sin / cos (:mod:`.interval`) their error is assumed
below ASIN_ABS_ERR = 2^-46 (tested against mpmath) and the results are widened by it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import interval as ia
from .boxes import halve
from .budget import BudgetClock, PavingBudget
from .envelopes import CompiledModel

Arr = NDArray[np.float64]
IB = tuple[Arr, Arr]

ASIN_ABS_ERR = 2.0 ** -46
_PI = np.pi
_PI_ERR = 2.0 ** -50  # |k np.pi - k pi| <= |k| (1.3e-16 + pi 2^-53) < |k| 2^-50 * 2


def _meet(a: IB, lo: Arr | float, hi: Arr | float) -> IB:
    return np.fmax(a[0], lo), np.fmin(a[1], hi)


def div(a: IB, b: IB) -> IB:
    """[a] / [b] outward rounded where 0 is not in [b]; [-inf, inf] elsewhere."""
    pos, negb = b[0] > 0.0, b[1] < 0.0
    ok = pos | negb
    bl = np.where(ok, b[0], 1.0)
    bh = np.where(ok, b[1], 1.0)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        q = (a[0] / bl, a[0] / bh, a[1] / bl, a[1] / bh)
        lo = np.fmin(np.fmin(q[0], q[1]), np.fmin(q[2], q[3]))
        hi = np.fmax(np.fmax(q[0], q[1]), np.fmax(q[2], q[3]))
        lo = np.where(np.isfinite(lo), ia.down(lo), lo)
        hi = np.where(np.isfinite(hi), ia.up(hi), hi)
    return np.where(ok, lo, -np.inf), np.where(ok, hi, np.inf)


def div_const(a: IB, c: float) -> IB:
    """[a] / c for a float constant c != 0, outward rounded (infinite bounds stay infinite)."""
    lo, hi = (a[0] / c, a[1] / c) if c > 0 else (a[1] / c, a[0] / c)
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(lo), ia.down(lo), lo), np.where(np.isfinite(hi), ia.up(hi), hi)


def _sub(a: IB, b: IB) -> IB:
    with np.errstate(invalid="ignore", over="ignore"):
        lo, hi = a[0] - b[1], a[1] - b[0]
        lo = np.where(np.isfinite(lo), ia.down(lo), lo)
        hi = np.where(np.isfinite(hi), ia.up(hi), hi)
    return lo, hi


def _sum(terms: list[IB]) -> IB:
    acc = terms[0]
    for t in terms[1:]:
        acc = ia.add(acc, t)
    return acc


def _scale(a: IB, k: int) -> IB:
    return ia.scale_int(a, k)


def _branch_shift(k: Arr, t_lo: Arr, t_hi: Arr, sign: Arr) -> IB:
    """k pi + sign * [t_lo, t_hi] widened for the errors of t (ASIN_ABS_ERR) and of k np.pi."""
    kp = k * _PI
    lo = np.where(sign > 0, kp + t_lo, kp - t_hi)
    hi = np.where(sign > 0, kp + t_hi, kp - t_lo)
    err = ASIN_ABS_ERR + np.abs(k) * (2 * _PI_ERR)
    return ia.down(lo - err), ia.up(hi + err)


def back_sin(x: IB, y: IB) -> IB:
    """Contract [x] with sin(x) in [y] (only where [x] is inside one monotone branch)."""
    ylo, yhi = np.clip(y[0], -1.0, 1.0), np.clip(y[1], -1.0, 1.0)
    lo, hi = x
    mono = ((hi - lo) < _PI) & ~ia._contains_critical(lo, hi, 0.5 * _PI) & ~ia._contains_critical(lo, hi, -0.5 * _PI)
    k = np.round(0.5 * (lo + hi) / _PI)
    sign = np.where(np.mod(k, 2.0) == 0.0, 1.0, -1.0)
    with np.errstate(invalid="ignore"):
        t_lo, t_hi = np.arcsin(ylo), np.arcsin(yhi)
    nlo, nhi = _branch_shift(k, t_lo, t_hi, sign)
    nlo = np.where(mono & (ylo <= yhi), nlo, -np.inf)
    nhi = np.where(mono & (ylo <= yhi), nhi, np.inf)
    return _meet(x, nlo, nhi)


def back_cos(x: IB, y: IB) -> IB:
    """Contract [x] with cos(x) in [y] (only where [x] is inside one monotone branch)."""
    ylo, yhi = np.clip(y[0], -1.0, 1.0), np.clip(y[1], -1.0, 1.0)
    lo, hi = x
    mono = ((hi - lo) < _PI) & ~ia._contains_critical(lo, hi, 0.0) & ~ia._contains_critical(lo, hi, _PI)
    k = np.floor(0.5 * (lo + hi) / _PI)
    even = np.mod(k, 2.0) == 0.0
    with np.errstate(invalid="ignore"):
        a_lo, a_hi = np.arccos(yhi), np.arccos(ylo)  # acos is decreasing
    # even k: x = k pi + acos(c); odd k: x = (k + 1) pi - acos(c)
    kk = np.where(even, k, k + 1.0)
    sign = np.where(even, 1.0, -1.0)
    nlo, nhi = _branch_shift(kk, a_lo, a_hi, sign)
    ok = mono & (ylo <= yhi)
    return _meet(x, np.where(ok, nlo, -np.inf), np.where(ok, nhi, np.inf))


class EnvelopeContractor:
    """HC4-revise contractors of envelope ``h`` of a compiled model, on batches (N, 2n)."""

    def __init__(self, model: CompiledModel, base_length: float, h: int, track_min: float, track_max: float,
                 iterations: int = 2) -> None:
        self.model = model
        self.B = float(base_length)
        self.env = model.envelopes[h]
        self.track_min, self.track_max = float(track_min), float(track_max)
        self.iterations = iterations

    # -- leaves -------------------------------------------------------------------------
    def _link(self, q: list[IB], k: int, n: int) -> IB:
        if k == 0:
            b = np.full(n, self.B)
            return b, b
        lo, hi = q[2 * k - 1]
        return np.maximum(lo, 0.0), np.maximum(hi, 0.0)

    def _set_link(self, q: list[IB], k: int, l: IB) -> None:
        """ℓ_k = max(q_{2k}, 0) in [l]: q in [l.lo, l.hi] if l.lo > 0, else q <= l.hi."""
        if k == 0:
            return
        c = 2 * k - 1
        q[c] = _meet(q[c], np.where(l[0] > 0.0, l[0], -np.inf), l[1])

    def _psi_cols(self, a: int, b: int) -> list[int]:
        return [2 * j for j in range(a, b)]

    # -- products ℓ_a ℓ_b f(psi) ----------------------------------------------------------
    def _fwd_term(self, q, a, b, n, trig):
        la, lb = self._link(q, a, n), self._link(q, b, n)
        cols = self._psi_cols(a, b)
        psi = _sum([q[c] for c in cols])
        p = ia.mul_nonneg(la, lb)
        f = ia.sin(psi) if trig == "sin" else ia.cos(psi)
        return la, lb, cols, psi, p, f, ia.mul(p, f)

    def _bwd_term(self, q, a, b, fw, t: IB, trig) -> None:
        la, lb, cols, psi, p, f, _ = fw
        p = _meet(p, *div(t, f))
        f = _meet(f, *div(t, p))
        # p = ℓ_a ℓ_b
        if a == 0:
            self._set_link(q, b, div_const(p, self.B))
        else:
            self._set_link(q, a, div(p, lb))
            self._set_link(q, b, div(p, la))
        psi = back_sin(psi, f) if trig == "sin" else back_cos(psi, f)
        vals = [q[c] for c in cols]
        for i, c in enumerate(cols):
            if len(cols) == 1:
                q[c] = _meet(q[c], *psi)
            else:
                others = _sum([v for j, v in enumerate(vals) if j != i])
                q[c] = _meet(q[c], *_sub(psi, others))

    # -- revise --------------------------------------------------------------------------
    def revise_cross(self, q: list[IB], ci: int, tlo: float, thi: float) -> None:
        n = q[0][0].shape[0]
        terms = self.model.cross[ci]
        if not terms:
            return
        fws = [self._fwd_term(q, a, b, n, "sin") for a, b, _ in terms]
        scaled = [_scale(fw[-1], coef) for fw, (_a, _b, coef) in zip(fws, terms)]
        c = _meet(_sum(scaled), tlo, thi)
        for i, (fw, (a, b, coef)) in enumerate(zip(fws, terms)):
            if len(scaled) == 1:
                s = c
            else:
                s = _meet(scaled[i], *_sub(c, _sum([v for j, v in enumerate(scaled) if j != i])))
            t = _meet(fw[-1], *(_scale(s, coef) if abs(coef) == 1 else div_const(s, float(coef))))
            self._bwd_term(q, a, b, fw, t, "sin")

    def revise_perimeter(self, q: list[IB], tlo: float, thi: float) -> None:
        n = q[0][0].shape[0]
        fwd = []
        ds = []
        for di in self.env.edges:
            c = self.model.dists[di]
            nz = [k for k, v in enumerate(c) if v]
            if len(nz) == 1:
                fwd.append(("link", nz[0]))
                ds.append(self._link(q, nz[0], n))
                continue
            sq = [(k, ia.sqr(self._link(q, k, n))) for k in nz]
            cr = []
            for i_, a in enumerate(nz):
                for b in nz[i_ + 1:]:
                    fw = self._fwd_term(q, a, b, n, "cos")
                    cr.append((a, b, 2 * c[a] * c[b], fw, _scale(fw[-1], 2 * c[a] * c[b])))
            terms = [s for _, s in sq] + [x[4] for x in cr]
            acc = _sum(terms)
            fwd.append(("dist", sq, cr, terms, acc))
            ds.append(ia.sqrt(acc))
        total = _meet(ia.sum_nonneg(ds), tlo, thi)
        for e, (node, d) in enumerate(zip(fwd, ds)):
            others = ia.sum_nonneg([x for j, x in enumerate(ds) if j != e]) if len(ds) > 1 else None
            de = _meet(d, *_sub(total, others)) if others is not None else _meet(d, *total)
            de = (np.maximum(de[0], 0.0), de[1])
            if node[0] == "link":
                self._set_link(q, node[1], de)
                continue
            _, sq, cr, terms, acc = node
            a_lo = np.where(de[0] > 0.0, ia.down(de[0] * de[0]), -np.inf)
            a_hi = ia.up(de[1] * de[1])
            acc = _meet(acc, a_lo, a_hi)
            for i, term in enumerate(terms):
                rest = _sum([x for j, x in enumerate(terms) if j != i])
                t = _meet(term, *_sub(acc, rest))
                if i < len(sq):
                    k = sq[i][0]
                    self._set_link(q, k, (np.where(t[0] > 0.0, ia.down(np.sqrt(np.maximum(t[0], 0.0))), 0.0),
                                          ia.up(np.sqrt(np.maximum(t[1], 0.0)))))
                else:
                    a, b, coef, fw, _ = cr[i - len(sq)]
                    tt = _meet(fw[-1], *div_const(t, float(coef)))
                    self._bwd_term(q, a, b, fw, tt, "cos")

    # -- contractors ---------------------------------------------------------------------
    @staticmethod
    def _split(lo: Arr, hi: Arr) -> list[IB]:
        return [(lo[:, j].copy(), hi[:, j].copy()) for j in range(lo.shape[1])]

    @staticmethod
    def _join(q: list[IB]) -> tuple[Arr, Arr, NDArray[np.bool_]]:
        lo = np.stack([x[0] for x in q], axis=1)
        hi = np.stack([x[1] for x in q], axis=1)
        empty = np.any(~(lo <= hi), axis=1)
        return lo, hi, empty

    def outer(self, lo: Arr, hi: Arr) -> tuple[Arr, Arr, NDArray[np.bool_]]:
        """Contract onto S_H: (lo, hi, empty). No point of S_H in a box is removed."""
        q = self._split(lo, hi)
        for _ in range(self.iterations):
            for ci in self.env.constraints:
                self.revise_cross(q, ci, 0.0, np.inf)
            self.revise_perimeter(q, self.track_min, self.track_max)
        return self._join(q)

    def _part(self, lo, hi, which) -> tuple[Arr, Arr, NDArray[np.bool_]]:
        q = self._split(lo, hi)
        for _ in range(self.iterations):
            if which[0] == "c":
                self.revise_cross(q, which[1], -np.inf, 0.0)
            elif which[0] == "lmin":
                self.revise_perimeter(q, -np.inf, self.track_min)
            else:
                self.revise_perimeter(q, self.track_max, np.inf)
        return self._join(q)

    def inner(self, lo: Arr, hi: Arr) -> tuple[Arr, Arr, NDArray[np.bool_]]:
        """Contract onto the closure of the complement of S_H: what is removed is in S_H.
        ``empty`` rows are boxes entirely inside S_H."""
        parts = [("c", ci) for ci in self.env.constraints] + [("lmin",), ("lmax",)]
        rlo = np.full_like(lo, np.inf)
        rhi = np.full_like(hi, -np.inf)
        for p in parts:
            plo, phi, pe = self._part(lo, hi, p)
            keep = ~pe[:, None]
            rlo = np.where(keep, np.minimum(rlo, plo), rlo)
            rhi = np.where(keep, np.maximum(rhi, phi), rhi)
        empty = np.any(~(rlo <= rhi), axis=1)
        return rlo, rhi, empty


def box_difference(olo: Arr, ohi: Arr, ilo: Arr, ihi: Arr) -> tuple[Arr, Arr, NDArray[np.intp]]:
    """[o] minus [i] (i inside o) as up to 2d closed boxes per row: (lo, hi, row index)."""
    rem_lo, rem_hi = olo.copy(), ohi.copy()
    out_lo, out_hi, rows = [], [], []
    idx = np.arange(olo.shape[0])
    for j in range(olo.shape[1]):
        for below in (True, False):  # the slab of what remains below [i] along j, then the one above
            m = rem_lo[:, j] < ilo[:, j] if below else ihi[:, j] < rem_hi[:, j]
            if not m.any():
                continue
            cut = ilo[m, j] if below else ihi[m, j]
            blo, bhi = rem_lo[m].copy(), rem_hi[m].copy()
            (bhi if below else blo)[:, j] = cut
            out_lo.append(blo)
            out_hi.append(bhi)
            rows.append(idx[m])
            (rem_lo if below else rem_hi)[m, j] = cut
    d = olo.shape[1]
    if not out_lo:
        return np.empty((0, d)), np.empty((0, d)), np.empty(0, dtype=np.intp)
    return np.concatenate(out_lo), np.concatenate(out_hi), np.concatenate(rows)


def pave_envelope_contractors(model: CompiledModel, base_length: float, h: int, root_lo: Arr, root_hi: Arr,
                              track_min: float, track_max: float, epsilon: float, *, chunk: int = 1 << 12,
                              iterations: int = 2, max_boxes: int = 5_000_000, clock: BudgetClock | None = None,
                              limit: int | None = None):
    """Algorithm 3 for envelope h: outer-contract, inner-contract, keep [o] minus [i] as inner boxes,
    bisect [i] (largest relative width) while its relative width exceeds epsilon, else boundary.
    Returns (inner_lo, inner_hi, boundary_lo, boundary_hi, processed).
    Budget: at most ``limit`` boxes processed (default ``max_boxes``), counted on ``clock`` (shared by
    the envelopes of one paving, which also carries the time budget); beyond, PavingTooLarge."""
    ia.assert_round_to_nearest()
    clock = clock or PavingBudget(max_boxes=max_boxes).start()
    limit = max_boxes if limit is None else limit
    C = EnvelopeContractor(model, base_length, h, track_min, track_max, iterations)
    width = root_hi - root_lo
    lo, hi = root_lo[None].astype(float).copy(), root_hi[None].astype(float).copy()
    in_lo, in_hi, bd_lo, bd_hi = [], [], [], []
    processed = 0
    while lo.shape[0]:
        clock.charge(lo.shape[0], limit)
        nxt_lo, nxt_hi = [], []
        for s in range(0, lo.shape[0], chunk):
            blo, bhi = lo[s:s + chunk], hi[s:s + chunk]
            processed += blo.shape[0]
            clock.check_time()
            olo, ohi, oe = C.outer(blo, bhi)
            olo, ohi = olo[~oe], ohi[~oe]
            if not olo.shape[0]:
                continue
            ilo, ihi, ie = C.inner(olo, ohi)
            in_lo.append(olo[ie])
            in_hi.append(ohi[ie])
            ne = ~ie
            olo, ohi, ilo, ihi = olo[ne], ohi[ne], ilo[ne], ihi[ne]
            ilo, ihi = np.maximum(ilo, olo), np.minimum(ihi, ohi)
            dlo, dhi, _ = box_difference(olo, ohi, ilo, ihi)
            in_lo.append(dlo)
            in_hi.append(dhi)
            rel = (ihi - ilo) / width
            small = rel.max(axis=1) <= epsilon
            bd_lo.append(ilo[small])
            bd_hi.append(ihi[small])
            ilo, ihi, rel = ilo[~small], ihi[~small], rel[~small]
            _, h1, l2, _ = halve(ilo, ihi, np.argmax(rel, axis=1))
            nxt_lo += [ilo, l2]
            nxt_hi += [h1, ihi]
        d = root_lo.shape[0]
        lo = np.concatenate(nxt_lo) if nxt_lo else np.empty((0, d))
        hi = np.concatenate(nxt_hi) if nxt_hi else np.empty((0, d))
    cat = lambda xs: np.concatenate(xs) if xs else np.empty((0, root_lo.shape[0]))  # noqa: E731
    ilo, ihi = cat(in_lo), cat(in_hi)
    full = np.all(ihi > ilo, axis=1)  # drop degenerate (zero-volume) inner boxes
    return ilo[full], ihi[full], cat(bd_lo), cat(bd_hi), processed
