"""Independent high-precision checker of planned paths (mpmath interval arithmetic).

Claim checked, for every segment [p, q] of a path with its claimed envelope set S:
at every point of the segment the convex hull of the wheels is one of the envelopes in S
and its perimeter is in [L_min, L_max] (and the point is inside the joint domain).

Argument: the segment is covered by sub-pieces (adaptive bisection of the parameter t);
each piece's bounding box is enclosed with mpmath's rigorous interval arithmetic (``iv``,
113-bit precision, outward rounded, sin/cos enclosures included) applied to the exact
float end points; on the box, every envelope is either proven excluded (one of its cross
products < 0 everywhere) or its perimeter L_H is proven inside the band, and the envelopes
not excluded are in S. Since at every point the true hull is an envelope that is not
excluded there, the claim follows for every point of the piece, hence of the segment. This
uses none of the planner's numpy interval code or paving boxes: only the path.

Angles are taken as real numbers (an unwrapped trajectory may leave [-π, π]: sin and cos
do not care; only non-periodic dimensions are checked against the domain).

Extra, independent of the characterisation: ``sample_hulls`` computes the actual convex hull
of the wheels (monotone chain in 113-bit arithmetic) at sample points and checks its
perimeter and that each waypoint's label is its hull.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import mpmath
import numpy as np

from .envelopes import compile_model
from .model import VgstvConfig, hull_order_of

PREC = 113


@dataclass
class CheckReport:
    ok: bool
    segments: int = 0
    pieces: int = 0
    failures: list[str] = field(default_factory=list)


class ExactChecker:
    def __init__(self, config: VgstvConfig, forbid_crossing: bool = False, prec: int = PREC) -> None:
        self.cfg = config
        self.model = compile_model(config.n_wheels, forbid_crossing)
        self.ctx = mpmath.iv
        self.prec = prec
        self.names = self.model.names

    # ---- interval evaluation of one box (lists of iv intervals)
    def _evaluate(self, box):
        iv = self.ctx
        m = self.model
        B = iv.mpf(self.cfg.base_length)
        links = [B] + [box[2 * k - 1] for k in range(1, m.n_links)]
        S, C = {}, {}
        for a, b in m.pairs:
            psi = box[2 * a]
            for j in range(a + 2, b + 1):
                psi = psi + box[2 * j - 2]
            prod = links[a] * links[b]
            S[a, b] = prod * iv.sin(psi)
            C[a, b] = prod * iv.cos(psi)
        crosses = []
        for terms in m.cross:
            acc = iv.mpf(0)
            for a, b, coef in terms:
                acc = acc + coef * S[a, b]
            crosses.append(acc)
        dists = []
        for c in m.dists:
            nz = [k for k, v in enumerate(c) if v]
            if len(nz) == 1:
                dists.append(links[nz[0]])
                continue
            acc = iv.mpf(0)
            for k in nz:
                acc = acc + links[k] ** 2
            for i, a in enumerate(nz):
                for b in nz[i + 1:]:
                    acc = acc + 2 * c[a] * c[b] * C[a, b]
            lo = max(acc.a, 0)
            dists.append(iv.sqrt(iv.mpf([lo, max(acc.b, lo)])))
        return crosses, dists

    def _piece_ok(self, box, claimed: set[int]) -> bool:
        crosses, dists = self._evaluate(box)
        lmin, lmax = self.cfg.track_min, self.cfg.track_max
        for h, env in enumerate(self.model.envelopes):
            if any(crosses[ci].b < 0 for ci in env.constraints):
                continue  # excluded on the piece
            if h not in claimed:
                return False
            total = dists[env.edges[0]]
            for di in env.edges[1:]:
                total = total + dists[di]
            if not (total.a >= lmin and total.b <= lmax):
                return False
        for i1, i2, i3, i4 in self.model.crossings:
            p1 = crosses[i1] * crosses[i2]
            p2 = crosses[i3] * crosses[i4]
            if not (p1.a >= 0 or p2.a >= 0):
                return False
        return True

    def check_segment(self, p, q, claimed: set[int], max_depth: int = 14) -> tuple[bool, int, str]:
        iv = self.ctx
        cfg = self.cfg
        per = cfg.periodic
        pieces = 0
        stack = [(Fraction(0), Fraction(1), 0)]
        while stack:
            t0, t1, depth = stack.pop()
            box = []
            for j in range(cfg.dim):
                pj, qj = mpmath.mpf(float(p[j])), mpmath.mpf(float(q[j]))
                if pj == qj:
                    box.append(iv.mpf(float(p[j])))
                    lo_j = hi_j = float(p[j])
                else:
                    a = iv.mpf(float(p[j])) + iv.mpf(t0.numerator) / t0.denominator * (iv.mpf(float(q[j])) - float(p[j]))
                    b = iv.mpf(float(p[j])) + iv.mpf(t1.numerator) / t1.denominator * (iv.mpf(float(q[j])) - float(p[j]))
                    box.append(iv.mpf([min(a.a, b.a), max(a.b, b.b)]))
                    lo_j, hi_j = box[-1].a, box[-1].b
                if not per[j] and (lo_j < cfg.lower[j] or hi_j > cfg.upper[j]):
                    return False, pieces, f"leaves the joint domain in q{j + 1}"
            pieces += 1
            if self._piece_ok(box, claimed):
                continue
            if depth >= max_depth:
                return False, pieces, f"not provable on t in [{float(t0):.6g}, {float(t1):.6g}]"
            tm = (t0 + t1) / 2
            stack.append((tm, t1, depth + 1))
            stack.append((t0, tm, depth + 1))
        return True, pieces, ""

    def check_path(self, points, segment_masks, labels=None, max_depth: int = 14) -> CheckReport:
        """Verify every segment (and, if given, that each waypoint label is its hull)."""
        with mpmath.workprec(self.prec):
            rep = CheckReport(True)
            pts = np.asarray(points, dtype=float)
            if len(segment_masks) != max(len(pts) - 1, 0):
                return CheckReport(False, failures=["one envelope set per segment expected"])
            for i in range(len(pts) - 1):
                claimed = {int(h) for h in np.flatnonzero(np.asarray(segment_masks[i]))}
                ok, n, why = self.check_segment(pts[i], pts[i + 1], claimed, max_depth)
                rep.segments += 1
                rep.pieces += n
                if not ok:
                    rep.ok = False
                    rep.failures.append(f"segment {i}: {why}")
            if labels is not None:
                for i, (p, lab) in enumerate(zip(pts, labels)):
                    order = self.hull_order(p)
                    true = "H" + "".join(str(w + 1) for w in order)
                    if lab != true and len(order) >= 3 and not self._nearly_valid(p, lab):
                        rep.ok = False
                        rep.failures.append(f"waypoint {i}: label {lab} but hull is {true}")
            return rep

    def _nearly_valid(self, q, label: str, rel: float = 1e-9) -> bool:
        """A degenerate waypoint (a wheel within rel of a hull edge) may carry either envelope."""
        if label not in self.names:
            return False
        env = self.model.envelopes[self.names.index(label)]
        box = [self.ctx.mpf(float(v)) for v in q]
        crosses, _ = self._evaluate(box)
        scale = (self.cfg.base_length + sum(abs(float(v)) for v in q[1::2])) ** 2
        return all(crosses[ci].b >= -rel * scale for ci in env.constraints)

    # ---- independent hull computations (no envelope characterisation)
    def wheels(self, q):
        mp = mpmath.mp
        x, y, phi = mp.mpf(0), mp.mpf(0), mp.mpf(0)
        pts = [(x, y), (mp.mpf(self.cfg.base_length), mp.mpf(0))]
        x, y = pts[1]
        for k in range(self.cfg.stages):
            phi += mp.mpf(float(q[2 * k]))
            ln = mp.mpf(float(q[2 * k + 1]))
            x, y = x + ln * mp.cos(phi), y + ln * mp.sin(phi)
            pts.append((x, y))
        return pts

    def hull_order(self, q) -> list[int]:
        with mpmath.workprec(self.prec):
            return hull_order_of(self.wheels(q))

    def hull_perimeter(self, q):
        with mpmath.workprec(self.prec):
            w = self.wheels(q)
            order = self.hull_order(q)
            if len(order) < 2:
                return mpmath.mpf(0)
            return sum(mpmath.sqrt((w[order[(i + 1) % len(order)]][0] - w[order[i]][0]) ** 2
                                   + (w[order[(i + 1) % len(order)]][1] - w[order[i]][1]) ** 2)
                       for i in range(len(order)))

    def sample_hulls(self, points, per_segment: int = 4) -> list[str]:
        """Hull perimeter at sample points of every segment; returns the violations found."""
        bad = []
        pts = np.asarray(points, dtype=float)
        for i in range(len(pts) - 1):
            for s in range(per_segment + 1):
                q = pts[i] + (s / per_segment) * (pts[i + 1] - pts[i])
                L = self.hull_perimeter(q)
                if not (self.cfg.track_min - 1e-9 <= L <= self.cfg.track_max + 1e-9):
                    bad.append(f"segment {i} sample {s}: hull perimeter {float(L):.9g}")
        return bad
