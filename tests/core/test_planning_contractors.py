"""Forward-backward contractors (b2p2_core.planning.contractors) and Algorithm 3.

Soundness is checked against an independent exact evaluation: the wheel positions are computed
with mpmath (200 bits) from the float joint values, and the envelope's conditions (consecutive
left turns, off-hull wheels left of every edge) and its perimeter from those coordinates."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from b2p2_core.planning.contractors import (
    EnvelopeContractor,
    back_cos,
    back_sin,
    box_difference,
    pave_envelope_contractors,
)
from b2p2_core.planning.envelopes import compile_model
from b2p2_core.planning.graph import BoxGraph
from b2p2_core.planning.model import VgstvConfig
from b2p2_core.planning.paving import box_adjacency, pave, pave_envelope

HALF_PI = math.pi / 2
ONE = VgstvConfig(1, 9.75, (-HALF_PI, 15.0), (HALF_PI, 20.0), 49.0, 50.0)
TWO = VgstvConfig(2, 12.5, (-math.pi, 5.0, -math.pi, 5.0), (math.pi, 20.0, math.pi, 20.0), 59.0, 62.0)


def exact_in_set(cfg: VgstvConfig, order: tuple[int, ...], q) -> bool:
    """Is q in S_H (every condition of H >= 0 and L_H in the band), computed exactly enough."""
    mp = mpmath.mp
    with mpmath.workprec(200):
        pts = [(mp.mpf(0), mp.mpf(0)), (mp.mpf(cfg.base_length), mp.mpf(0))]
        x, y, phi = pts[1][0], pts[1][1], mp.mpf(0)
        for k in range(cfg.stages):
            phi += mp.mpf(float(q[2 * k]))
            ln = mp.mpf(float(q[2 * k + 1]))
            x, y = x + ln * mp.cos(phi), y + ln * mp.sin(phi)
            pts.append((x, y))

        def cr(o, a, b):
            return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

        k = len(order)
        for i in range(k):
            a, b, c = (pts[order[(i + j) % k]] for j in range(3))
            if cr(a, b, c) < 0:
                return False
        for w in range(len(pts)):
            if w in order:
                continue
            for i in range(k):
                if cr(pts[order[i]], pts[order[(i + 1) % k]], pts[w]) < 0:
                    return False
        per = sum(mp.sqrt((pts[order[(i + 1) % k]][0] - pts[order[i]][0]) ** 2
                          + (pts[order[(i + 1) % k]][1] - pts[order[i]][1]) ** 2) for i in range(k))
        return bool(cfg.track_min <= per <= cfg.track_max)


def random_boxes(cfg: VgstvConfig, name: str, n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """Half anywhere in the domain, half centred on corners of inner
    or boundary boxes of a coarse contractor paving of the envelope (near its set and its boundary), of random relative sizes."""
    w = cfg.hi - cfg.lo
    size = w * rng.choice([0.5, 0.2, 0.08, 0.03, 0.01, 0.003], size=(n, 1)) * rng.uniform(0.3, 1.0, size=(n, cfg.dim))
    lo = cfg.lo + rng.uniform(0, 1, size=(n, cfg.dim)) * (w - size)
    model = compile_model(cfg.n_wheels)
    i_lo, i_hi, b_lo, b_hi, _n = pave_envelope_contractors(model, cfg.base_length, model.index(name), cfg.lo, cfg.hi,
                                                           cfg.track_min, cfg.track_max, 1 / 16)
    s_lo, s_hi = np.concatenate([i_lo, b_lo]), np.concatenate([i_hi, b_hi])
    m = n // 2
    pick = rng.integers(0, s_lo.shape[0], m)
    corner = np.where(rng.uniform(0, 1, (m, cfg.dim)) < 0.5, s_lo[pick], s_hi[pick])
    lo[:m] = np.clip(corner - size[:m] * rng.uniform(0, 1, (m, cfg.dim)), cfg.lo, cfg.hi - size[:m])
    return lo, lo + size


def sample_in(lo, hi, k, rng):
    """k points of each box; a third of the coordinates snapped to a face."""
    t = rng.uniform(0, 1, size=(k,) + lo.shape)
    snap = rng.uniform(0, 1, size=t.shape) < 0.15
    t = np.where(snap, np.round(t), t)
    return lo + t * (hi - lo)


CASES = [(ONE, "H123"), (ONE, "H132"), (TWO, "H1234"), (TWO, "H124"), (TWO, "H1243"), (TWO, "H123")]


@pytest.mark.parametrize("cfg,name", CASES)
def test_outer_never_removes_a_point_of_the_set_and_inner_removes_only_points_of_it(cfg, name) -> None:
    rng = np.random.default_rng(abs(hash(name)) % 1000 + cfg.stages)
    model = compile_model(cfg.n_wheels)
    h = model.index(name)
    order = model.envelopes[h].order
    C = EnvelopeContractor(model, cfg.base_length, h, cfg.track_min, cfg.track_max)
    lo, hi = random_boxes(cfg, name, 2000, rng)
    olo, ohi, oe = C.outer(lo, hi)
    ilo, ihi, ie = C.inner(lo, hi)
    assert np.all(oe | (np.all(olo >= lo, axis=1) & np.all(ohi <= hi, axis=1)))
    shrunk = ~oe & np.any((olo > lo) | (ohi < hi), axis=1)
    removed_inner = ie | np.any((ilo > lo) | (ihi < hi), axis=1)
    # the contractors do something on these boxes (else the test below would be vacuous)
    assert oe.sum() + shrunk.sum() >= 50
    assert removed_inner.sum() >= 10
    removed = 0
    for i in np.flatnonzero(oe | shrunk | removed_inner)[:400]:
        pts = sample_in(lo[i], hi[i], 12, rng)
        for p in pts:
            in_outer = (not oe[i]) and bool(np.all(p >= olo[i]) and np.all(p <= ohi[i]))
            in_inner_hull = (not ie[i]) and bool(np.all(p >= ilo[i]) and np.all(p <= ihi[i]))
            if not in_outer or not in_inner_hull:
                ok = exact_in_set(cfg, order, p)
                if not in_outer:
                    assert not ok, f"outer contractor removed a point of S_{name}: {p.tolist()}"
                else:
                    removed += 1
                    assert ok, f"inner contractor removed a point outside S_{name}: {p.tolist()}"
    assert removed >= 20


def test_back_sin_and_cos_are_sound_against_mpmath() -> None:
    rng = np.random.default_rng(3)
    n = 4000
    c = rng.uniform(-7, 7, n)
    r = rng.uniform(0, 1.5, n) * rng.choice([1.0, 1e-3, 1e-8], n)
    x = (c - r, c + r)
    for fn, back in ((mpmath.sin, back_sin), (mpmath.cos, back_cos)):
        # targets: the image of a random sub-interval, so the sub-interval must survive
        t0 = x[0] + rng.uniform(0, 1, n) * (x[1] - x[0])
        t1 = t0 + rng.uniform(0, 1, n) * (x[1] - t0)
        with mpmath.workprec(120):
            v0 = np.array([float(fn(mpmath.mpf(float(a)))) for a in t0])
            v1 = np.array([float(fn(mpmath.mpf(float(a)))) for a in t1])
        ylo = np.nextafter(np.minimum(v0, v1), -np.inf)
        yhi = np.nextafter(np.maximum(v0, v1), np.inf)
        nlo, nhi = back(x, (ylo, yhi))
        assert np.all(nlo <= t0) and np.all(nhi >= t1)
        assert np.mean((nhi - nlo) < 0.5 * (x[1] - x[0])) > 0.2  # it does contract


def test_box_difference_covers_exactly() -> None:
    rng = np.random.default_rng(5)
    olo, ohi = np.zeros((50, 3)), np.ones((50, 3))
    a, b = rng.uniform(0, 1, (50, 3)), rng.uniform(0, 1, (50, 3))
    ilo, ihi = np.minimum(a, b), np.maximum(a, b)
    dlo, dhi, rows = box_difference(olo, ohi, ilo, ihi)
    vol = np.zeros(50)
    np.add.at(vol, rows, np.prod(dhi - dlo, axis=1))
    assert np.allclose(vol + np.prod(ihi - ilo, axis=1), 1.0)


def _components(lo: np.ndarray, hi: np.ndarray) -> int:
    """Connected components of closed boxes touching along a face or overlapping (brute force)."""
    n = lo.shape[0]
    rows, cols = [], []
    for s in range(0, n, 512):
        a_lo, a_hi = lo[s:s + 512, None], hi[s:s + 512, None]
        ov = np.minimum(a_hi, hi[None]) - np.maximum(a_lo, lo[None])
        ok = np.all(ov >= 0, axis=2) & (np.sum(ov == 0, axis=2) <= 1)
        i, j = np.nonzero(ok)
        rows.append(i + s)
        cols.append(j)
    r, c = np.concatenate(rows), np.concatenate(cols)
    g = coo_matrix((np.ones(r.size), (r, c)), shape=(n, n))
    return connected_components(g, directed=False)[0]


@pytest.mark.parametrize("q2_low,expected", [(16.0, 2), (15.0, 1)])
def test_algorithm_3_gives_the_topology_of_fig_4_21(q2_low, expected) -> None:
    """Per-envelope pavings (contractors) merged: the topology of SIVIA (Fig. 4.21 a, b)."""
    cfg = VgstvConfig(1, 9.75, (-HALF_PI, q2_low), (HALF_PI, 20.0), 49.0, 50.0)
    model = compile_model(3)
    for name in ("H123", "H132"):
        lo, hi, blo, bhi, n = pave_envelope_contractors(model, cfg.base_length, model.index(name), cfg.lo, cfg.hi,
                                                        cfg.track_min, cfg.track_max, 1 / 256)
        assert lo.shape[0] > 0
        # every inner box is in S_H (exact check at random points, faces and corners included)
        rng = np.random.default_rng(1)
        order = model.envelopes[model.index(name)].order
        for i in rng.choice(lo.shape[0], 60, replace=False):
            for p in sample_in(lo[i], hi[i], 4, rng):
                assert exact_in_set(cfg, order, p)
    p = pave(cfg, 1 / 256, method="contractors", progress=False)
    assert p.stats["method"] == "contractors"
    g = BoxGraph(p)
    assert g.n_components == expected
    assert _components(p.lo, p.hi) == expected  # the sweep adjacency against brute force
    ref = BoxGraph(pave(cfg, 1 / 256, progress=False))
    assert ref.n_components == expected
    if expected == 1:
        flat = g.locate(np.array([0.0, 15.1]))  # the flat posture joining H123 and H132
        assert flat.size >= 1


def test_box_adjacency_equals_brute_force_with_wrap() -> None:
    rng = np.random.default_rng(9)
    root_lo, root_hi = np.array([-math.pi, 0.0]), np.array([math.pi, 1.0])
    lo = np.column_stack([rng.choice(np.linspace(-math.pi, math.pi, 9)[:-1], 300), rng.choice(np.linspace(0, 1, 9)[:-1], 300)])
    hi = lo + np.array([2 * math.pi / 8, 1 / 8]) * rng.choice([1.0, 0.5], (300, 2))
    hi[:, 0] = np.minimum(hi[:, 0], math.pi)
    e = box_adjacency(lo, hi, root_lo, root_hi, np.array([True, False]))
    ref = set()
    for i in range(300):
        for j in range(i + 1, 300):
            for shift in (0.0, 2 * math.pi, -2 * math.pi):
                a0, a1 = lo[i] + [shift, 0], hi[i] + [shift, 0]
                ov = np.minimum(a1, hi[j]) - np.maximum(a0, lo[j])
                if np.all(ov >= 0) and np.sum(ov == 0) <= 1:
                    ref.add((i, j))
    assert set(map(tuple, e.tolist())) == ref


def test_pave_contractors_inner_boxes_are_feasible_on_two_stages() -> None:
    cfg = VgstvConfig(2, 12.5, (-math.pi, 5.0, -math.pi, 5.0), (math.pi, 20.0, math.pi, 20.0), 59.0, 62.0)
    p = pave(cfg, 1 / 16, method="contractors", progress=False)
    assert p.size > 20
    from b2p2_core.planning.model import hull_perimeter
    rng = np.random.default_rng(4)
    for i in range(p.size):
        for q in sample_in(p.lo[i], p.hi[i], 20, rng):
            assert 59.0 - 1e-9 <= hull_perimeter(cfg, q) <= 62.0 + 1e-9
    assert p.possible.any(axis=1).all()


def test_algorithm_3_agrees_with_the_inclusion_paving_of_the_same_csp() -> None:
    """Same CSP, two solvers: the inner sets cover each other up to the boundary boxes."""
    cfg = VgstvConfig(1, 9.75, (-HALF_PI, 15.0), (HALF_PI, 20.0), 49.0, 50.0)
    model = compile_model(3)
    lo, hi, blo, bhi, _ = pave_envelope_contractors(model, cfg.base_length, model.index("H123"), cfg.lo, cfg.hi,
                                                    cfg.track_min, cfg.track_max, 1 / 128)
    s_lo, s_hi, _nb, _ne = pave_envelope(cfg, "H123", 1 / 128)
    area = lambda a, b: float(np.sum(np.prod(b - a, axis=1)))  # noqa: E731
    # contractors keep more of the set proven (inner boxes are not cut to the grid)
    assert area(lo, hi) >= area(s_lo, s_hi)
    # random points of the SIVIA inner set are in the contractor paving's inner or boundary boxes
    rng = np.random.default_rng(2)
    allo, alhi = np.concatenate([lo, blo]), np.concatenate([hi, bhi])
    for i in rng.choice(s_lo.shape[0], 100, replace=False):
        p = sample_in(s_lo[i], s_hi[i], 1, rng)[0]
        assert np.any(np.all((allo <= p) & (p <= alhi), axis=1))


def test_paths_on_a_contractor_paving_pass_the_exact_checker(tmp_path) -> None:
    """Planner on the merged contractor paving: H123 -> flat posture -> H132 (Fig. 4.21 b),
    verified with mpmath by ExactChecker (nothing from the planner but the path)."""
    from b2p2_core.planning.checker import ExactChecker
    from b2p2_core.planning.paving import cached_pave
    from b2p2_core.planning.planner import Planner

    cfg = VgstvConfig(1, 9.75, (-HALF_PI, 15.0), (HALF_PI, 20.0), 49.0, 50.0)
    p = cached_pave(cfg, 1 / 256, method="contractors", directory=tmp_path, progress=False)
    again = cached_pave(cfg, 1 / 256, method="contractors", directory=tmp_path, progress=False)
    assert again.stats["cached"] and again.stats["method"] == "contractors" and again.size == p.size
    pl = Planner(p)
    chk = ExactChecker(cfg)
    rng = np.random.default_rng(11)
    done = 0
    for _ in range(6):
        s = pl.graph.centre[rng.integers(pl.graph.n)]
        g = pl.graph.centre[rng.integers(pl.graph.n)]
        if s[0] * g[0] >= 0:
            g = g * np.array([-1.0, 1.0])  # opposite sides: through the flat posture
        res = pl.plan(s, g)
        if not res.ok:
            continue
        rep = chk.check_path(res.points, res.segment_masks, res.envelopes)
        assert rep.ok, rep.failures
        assert {"H123", "H132"} <= set(res.envelopes)
        done += 1
    assert done >= 3


def test_plan_cli_method_contractors(tmp_path, capsys) -> None:
    pytest.importorskip("matplotlib")
    plan_cli = pytest.importorskip("b2p2_planning.nodes.plan_cli")
    rc = plan_cli.main(["--cache-dir", str(tmp_path), "pave", "--robot", "thesis_1stage", "--method", "contractors"])
    assert rc == 0 and "2 components" in capsys.readouterr().out
    rc = plan_cli.main(["--cache-dir", str(tmp_path), "plan", "--robot", "thesis_1stage_joined", "--method",
                        "contractors", "--start=0.9,16.2", "--goal=-0.9,16.2"])
    assert rc == 0 and capsys.readouterr().out.startswith("OK")


def test_planner_pool_paving_method(tmp_path) -> None:
    pytest.importorskip("b2p2_planning.service")
    from b2p2_planning.service import PlannerPool

    with pytest.raises(ValueError):
        PlannerPool(cache_dir=str(tmp_path), paving_method="magic")
    pool = PlannerPool(cache_dir=str(tmp_path), paving_method="contractors")
    cfg, eps = pool.named["thesis_1stage"]
    pl, built = pool.planner(cfg, eps)
    assert built and pl.paving.stats["method"] == "contractors" and pl.graph.n_components == 2


def test_numpy_asin_acos_error_is_below_the_assumed_bound() -> None:
    """ASIN_ABS_ERR (2^-46) covers numpy's arcsin / arccos, measured against 120-bit mpmath,
    near +-1 (where the derivative is unbounded) included."""
    from b2p2_core.planning.contractors import ASIN_ABS_ERR

    rng = np.random.default_rng(8)
    x = np.concatenate([rng.uniform(-1, 1, 3000), 1 - 10.0 ** -rng.uniform(1, 16, 500),
                        -1 + 10.0 ** -rng.uniform(1, 16, 500), [-1.0, 0.0, 1.0]])
    worst = 0.0
    with mpmath.workprec(120):
        for v in x:
            for f, g in ((np.arcsin, mpmath.asin), (np.arccos, mpmath.acos)):
                worst = max(worst, abs(float(mpmath.mpf(float(f(v))) - g(mpmath.mpf(float(v))))))
    assert worst < ASIN_ABS_ERR / 8, worst
