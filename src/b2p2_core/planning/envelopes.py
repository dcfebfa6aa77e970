"""Convex envelopes of an n-stage VGSTV: enumeration (4.15, Algorithm 1) and
characterisation E_H = (G_H, J_H, K_H) (4.16-4.26), compiled to rotation-invariant terms.

Enumeration. An envelope H is the cyclic, counter-clockwise order in which the wheels
touch the track. Algorithm 1: every combination of k = 3..m wheels (m = n + 2) with each of
its (k - 1)! non-cyclic permutations (the first, smallest wheel fixed), so
count(m) = sum_k C(m, k) (k - 1)! (4.15): 2 for 3 wheels, 14 for 4, 74 for 5, 394 for 6.
The thesis prints 12 for 4 wheels (Table 4.2): its Table 4.1 lists the combinations
123, 124, 234 and misses 134 (it computes C(4,3) = 3), i.e. H134 and H143 (wheel 2 inside
the triangle 1-3-4), which a real 2-stage robot can take (tests/core/test_planning_envelopes.py
shows such a posture). ``thesis_table_4_2()`` gives the thesis's 12; the solver uses all.

Characterisation (all tests are z-components of cross products, ``cross(U, W) >= 0`` means
W turns left of U):
- G_H: each consecutive triple of hull wheels turns left (4.18);
- J_H: each wheel off the hull lies left of every hull edge (4.19);
- G+_H (k >= 5 only, added here): each hull wheel lies left of every non-adjacent hull edge.
  Consecutive left turns alone accept a pentagram (a 5-cycle winding twice) whose "perimeter"
  is not the hull's; with G+ the conditions are the half-plane description of a convex
  polygon, necessary and sufficient. For k <= 4 G+ is implied by G and is not added.
- K_H (optional, ``forbid_crossing``): the robot's links must not cross (4.20). The thesis
  writes both same-side products >= 0, which also forbids legal postures; two segments cross
  iff both products are < 0, so "no crossing" is max(p1, p2) >= 0, used here. The thesis
  applies K from 5 wheels on and keeps the crossing envelopes (H1423, ...) for 4 wheels, so
  the default is off.

Rotation invariance: every wheel-to-wheel vector is a signed sum of links,
V_ij = sum_k c_k ℓ_k u(Φ_k), so cross(V, W) = sum_{a<b} (c_a d_b - c_b d_a) ℓ_a ℓ_b sin(Φ_b - Φ_a)
and |V|^2 = sum c_a^2 ℓ_a^2 + 2 sum_{a<b} c_a c_b ℓ_a ℓ_b cos(Φ_b - Φ_a), where
Φ_b - Φ_a = q_{2a+1} + ... + q_{2b-1} only involves the joints between the two links.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import lru_cache


def envelope_name(order: tuple[int, ...]) -> str:
    """'H1243' for the 0-based order (0, 1, 3, 2) (wheels are numbered from 1)."""
    return "H" + "".join(str(w + 1) if w < 9 else f"({w + 1})" for w in order)


def envelope_count(n_wheels: int) -> int:
    """(4.15): sum over k = 3..m of C(m, k) (k - 1)!."""
    return sum(math.comb(n_wheels, k) * math.factorial(k - 1) for k in range(3, n_wheels + 1))


@lru_cache(maxsize=16)
def enumerate_envelopes(n_wheels: int) -> tuple[tuple[int, ...], ...]:
    """Algorithm 1: all envelopes (0-based cyclic orders), largest class first."""
    if n_wheels < 3:
        raise ValueError("a VGSTV has at least 3 wheels")
    out: list[tuple[int, ...]] = []
    for k in range(n_wheels, 2, -1):
        for comb in itertools.combinations(range(n_wheels), k):
            first, rest = comb[0], comb[1:]
            for perm in itertools.permutations(rest):
                out.append((first, *perm))
    return tuple(out)


def thesis_table_4_2() -> tuple[str, ...]:
    """The 12 envelopes the thesis lists for 4 wheels (Table 4.2)."""
    return ("H1234", "H1243", "H1423", "H1432", "H1342", "H1324",
            "H123", "H132", "H124", "H142", "H234", "H243")


def vector(i: int, j: int, n_links: int) -> tuple[int, ...]:
    """Link coefficients of V_ij = wheel j - wheel i (0-based wheels, link k joins wheels k, k+1)."""
    c = [0] * n_links
    if j > i:
        for k in range(i, j):
            c[k] = 1
    else:
        for k in range(j, i):
            c[k] = -1
    return tuple(c)


def cross_terms(u: tuple[int, ...], w: tuple[int, ...]) -> tuple[tuple[int, int, int], ...]:
    """cross(U, W) as ((a, b, coef), ...) over link pairs a < b of ℓ_a ℓ_b sin(Φ_b - Φ_a)."""
    out = []
    for a in range(len(u)):
        for b in range(a + 1, len(u)):
            coef = u[a] * w[b] - u[b] * w[a]
            if coef:
                out.append((a, b, coef))
    return tuple(out)


@dataclass(frozen=True)
class Envelope:
    order: tuple[int, ...]
    name: str
    constraints: tuple[int, ...]  # indices into CompiledModel.cross (each must be >= 0)
    kinds: tuple[str, ...]  # "G", "J" or "G+" per constraint
    edges: tuple[int, ...]  # indices into CompiledModel.dists (perimeter = sum)


@dataclass(frozen=True)
class CompiledModel:
    """Everything needed to evaluate all envelopes of an m-wheel robot on boxes."""

    n_wheels: int
    n_links: int
    pairs: tuple[tuple[int, int], ...]  # link pairs (a, b), a < b
    cross: tuple[tuple[tuple[int, int, int], ...], ...]  # unique cross products (terms)
    dists: tuple[tuple[int, ...], ...]  # unique |V_ij| (i < j) as link coefficient vectors
    envelopes: tuple[Envelope, ...]
    crossings: tuple[tuple[int, int, int, int], ...]  # (cross idx) p1a, p1b, p2a, p2b per link pair
    forbid_crossing: bool

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(e.name for e in self.envelopes)

    def index(self, name: str) -> int:
        return self.names.index(name)


@lru_cache(maxsize=16)
def compile_model(n_wheels: int, forbid_crossing: bool = False,
                  only: tuple[str, ...] | None = None) -> CompiledModel:
    """Compile the characterisation of every envelope (or only the named ones)."""
    n_links = n_wheels - 1
    pairs = tuple((a, b) for a in range(n_links) for b in range(a + 1, n_links))
    cross: dict[tuple, int] = {}
    dists: dict[tuple, int] = {}

    def cross_idx(u, w) -> int:
        t = cross_terms(u, w)
        return cross.setdefault(t, len(cross))

    def dist_idx(i: int, j: int) -> int:
        i, j = min(i, j), max(i, j)
        return dists.setdefault(vector(i, j, n_links), len(dists))

    V = lambda i, j: vector(i, j, n_links)  # noqa: E731
    envs = []
    for order in enumerate_envelopes(n_wheels):
        if only is not None and envelope_name(order) not in only:
            continue
        k = len(order)
        cons: list[int] = []
        kinds: list[str] = []
        for i in range(k):  # G: consecutive triples turn left
            a, b, c = order[i], order[(i + 1) % k], order[(i + 2) % k]
            cons.append(cross_idx(V(a, b), V(b, c)))
            kinds.append("G")
        off = [w for w in range(n_wheels) if w not in order]
        for w in off:  # J: off-hull wheels left of every edge
            for i in range(k):
                a, b = order[i], order[(i + 1) % k]
                cons.append(cross_idx(V(a, b), V(a, w)))
                kinds.append("J")
        if k >= 5:  # G+: hull wheels left of non-adjacent edges
            for i in range(k):
                a, b = order[i], order[(i + 1) % k]
                for p in order:
                    if p in (a, b, order[(i + 2) % k]):
                        continue
                    cons.append(cross_idx(V(a, b), V(a, p)))
                    kinds.append("G+")
        edges = tuple(dist_idx(order[i], order[(i + 1) % k]) for i in range(k))
        envs.append(Envelope(order, envelope_name(order), tuple(cons), tuple(kinds), edges))
    crossings = []
    if forbid_crossing:
        for p in range(n_links):
            for r in range(p + 2, n_links):
                # link p joins wheels p, p+1; link r joins r, r+1
                crossings.append((cross_idx(V(p, p + 1), V(p, r)), cross_idx(V(p, p + 1), V(p, r + 1)),
                                  cross_idx(V(r, r + 1), V(r, p)), cross_idx(V(r, r + 1), V(r, p + 1))))
    return CompiledModel(n_wheels, n_links, pairs, tuple(cross), tuple(dists), tuple(envs),
                         tuple(crossings), forbid_crossing)


