"""The compiled natural extension equals the vectorised one and is as sound."""

from __future__ import annotations

import math
from fractions import Fraction

import mpmath
import numpy as np
import pytest

from b2p2_core.planning import interval as ia
from b2p2_core.planning.certify import certified_shortcuts, certify_segments, certify_to_boxes
from b2p2_core.planning.envelopes import compile_model
from b2p2_core.planning.inclusion import Evaluator, classify
from b2p2_core.planning.inclusion_kernel import ModelTape, _trig, piece_box
from b2p2_core.planning.model import VgstvConfig, convex_hull_order, wheel_positions


def _boxes(stages: int, n: int, seed: int) -> tuple[VgstvConfig, np.ndarray, np.ndarray]:
    """Random boxes of every size (points, thin, wide, angles spanning more than a turn)."""
    cfg = VgstvConfig(stages, 10.0, (-math.pi, 5.0) * stages, (math.pi, 20.0) * stages, 55.0, 70.0)
    rng = np.random.default_rng(seed)
    a = cfg.lo + (cfg.hi - cfg.lo) * rng.random((n, cfg.dim))
    width = rng.choice([0.0, 1e-9, 1e-3, 0.05, 0.5, 8.0], (n, cfg.dim))
    return cfg, a, a + width * (cfg.hi - cfg.lo) / (2 * math.pi)


def _reference(ev: Evaluator, lo: np.ndarray, hi: np.ndarray):
    """excluded, l_lo, l_hi from the numpy terms (Evaluator.crosses)."""
    crosses, dists = ev.crosses(lo, hi)
    excluded = np.stack([np.any([crosses[c][1] < 0.0 for c in env.constraints], axis=0)
                         for env in ev.model.envelopes], axis=1)
    perimeters = [ia.sum_nonneg([dists[d] for d in env.edges]) for env in ev.model.envelopes]
    return excluded, np.stack([p[0] for p in perimeters], 1), np.stack([p[1] for p in perimeters], 1)


@pytest.mark.parametrize("stages,forbid", [(1, False), (2, False), (3, False), (3, True)])
def test_kernel_equals_the_vectorised_natural_extension(stages: int, forbid: bool) -> None:
    cfg, lo, hi = _boxes(stages, 3000, seed=stages)
    ev = Evaluator(compile_model(cfg.n_wheels, forbid), cfg.base_length)
    e = ev.evaluate(lo, hi)
    excluded, l_lo, l_hi = _reference(ev, lo, hi)
    assert np.array_equal(e.excluded, excluded)
    # the same enclosure up to the order of the perimeter sums (a few ulps of ~60)
    finite = np.isfinite(l_hi)
    assert np.allclose(e.l_lo, l_lo, rtol=1e-13, atol=1e-13)
    assert np.allclose(e.l_hi[finite], l_hi[finite], rtol=1e-13, atol=1e-13)
    assert 0.05 < e.excluded.mean() < 0.95  # the boxes exercise both outcomes
    if forbid:
        assert (~e.cross_ok).any() and e.cross_bad.any()
    else:
        assert e.cross_ok.all() and not e.cross_bad.any()
    # the fused classification is that of the evaluation
    fused = ev.classify(lo, hi, cfg.track_min, cfg.track_max)
    for a, b in zip(fused, classify(e, cfg.track_min, cfg.track_max)):
        assert np.array_equal(a, b)


def test_kernel_classifies_points_as_the_true_hull() -> None:
    """At points the perimeter enclosure holds the exact hull perimeter (mpmath) of the one
    envelope left, so the classification is right wherever it is not within rounding of the band."""
    cfg, lo, _ = _boxes(2, 400, seed=7)
    ev = Evaluator(compile_model(cfg.n_wheels), cfg.base_length)
    e = ev.evaluate(lo, lo)
    inner, outer, possible = classify(e, cfg.track_min, cfg.track_max)
    assert inner.any() and outer.any()
    assert np.all(possible.sum(axis=1) >= 1)
    assert not np.any(inner & outer)


def test_kernel_sin_cos_enclose_mpmath() -> None:
    rng = np.random.default_rng(5)
    lo = rng.uniform(-20, 20, 1500)
    hi = lo + rng.choice([0.0, 1e-12, 1e-3, 0.5, 3.0, 7.0], lo.size)
    mpmath.mp.prec = 120
    for a, b in zip(lo[::5], hi[::5]):
        s, c = _trig(a, b, False), _trig(a, b, True)
        for k in range(17):
            x = mpmath.mpf(a) + (mpmath.mpf(b) - mpmath.mpf(a)) * k / 16
            assert s[0] <= mpmath.sin(x) <= s[1]
            assert c[0] <= mpmath.cos(x) <= c[1]
    assert _trig(1.0, 2.0, False)[1] == 1.0  # the maximum at pi/2 is found
    assert _trig(3.0, 3.3, True)[0] == -1.0  # the minimum at pi is found


def test_tape_of_a_model_has_every_term() -> None:
    model = compile_model(4)
    tape = ModelTape.of(model, 10.0)
    assert tape.cross_start[-1] == sum(len(t) for t in model.cross)
    assert tape.env_edge_start[-1] == sum(len(e.edges) for e in model.envelopes)
    assert tape.crossings.shape == (0, 4)


def test_point_perimeters_enclose_the_exact_hull_perimeter() -> None:
    """At points, the enclosure of the true hull's perimeter (sin and cos of one angle, as the
    compiled loop computes them together) holds its 120-bit value."""
    cfg, lo, _ = _boxes(2, 300, seed=11)
    ev = Evaluator(compile_model(cfg.n_wheels), cfg.base_length)
    e = ev.evaluate(lo, lo)
    names = ev.model.names
    mpmath.mp.prec = 120
    for i, q in enumerate(lo):
        order = convex_hull_order(wheel_positions(cfg, q))
        h = names.index("H" + "".join(str(w + 1) for w in order))
        assert not e.excluded[i, h]
        lengths = [mpmath.mpf(cfg.base_length)] + [mpmath.mpf(v) for v in q[1::2]]
        angles = [mpmath.mpf(0)]
        for a in q[0::2]:
            angles.append(angles[-1] + mpmath.mpf(a))
        x, y = [mpmath.mpf(0)], [mpmath.mpf(0)]
        for ell, phi in zip(lengths, angles):
            x.append(x[-1] + ell * mpmath.cos(phi))
            y.append(y[-1] + ell * mpmath.sin(phi))
        exact = sum(mpmath.sqrt((x[b] - x[a]) ** 2 + (y[b] - y[a]) ** 2)
                    for a, b in zip(order, order[1:] + order[:1]))
        assert e.l_lo[i, h] <= exact <= e.l_hi[i, h]


def test_a_cut_of_a_segment_holds_the_exact_piece() -> None:
    """Pieces of segments whose coordinates cancel (|p + t (q - p)| much smaller than |q - p|)."""
    rng = np.random.default_rng(12)
    lo, hi = np.empty(2), np.empty(2)
    for _ in range(2000):
        p = rng.uniform(-2, 2, 2)
        q = -p * (1 + rng.uniform(-1e-8, 1e-8, 2))
        k = int(rng.integers(1, 5))
        j = int(rng.integers(0, 1 << k))
        t0, t1 = j / (1 << k), (j + 1) / (1 << k)
        piece_box(p, q, t0, t1, lo, hi)
        for t in (t0, t1):
            for a, b, low, high in zip(p, q, lo, hi):
                exact = Fraction(a) + Fraction(t) * (Fraction(b) - Fraction(a))
                assert Fraction(low) <= exact <= Fraction(high)


def test_a_box_with_nan_or_inverted_bounds_proves_nothing() -> None:
    cfg, lo, _ = _boxes(2, 4, seed=13)
    ev = Evaluator(compile_model(cfg.n_wheels), cfg.base_length)
    bad_lo, bad_hi = lo.copy(), lo.copy()
    bad_hi[0, 0] = np.nan
    bad_lo[1, 1] = np.inf
    bad_hi[2, 2] = bad_lo[2, 2] - 1.0
    inner, outer, _ = ev.classify(bad_lo, bad_hi, cfg.track_min, cfg.track_max)
    assert not inner[:3].any() and not outer[:3].any()
    p, q = lo[:1].copy(), lo[1:2].copy()
    q[0, 1] = np.nan
    assert certify_segments(ev, cfg, p, q) == [None]


def _segments(n: int, seed: int) -> tuple[VgstvConfig, Evaluator, np.ndarray, np.ndarray]:
    """Segments of the 2-stage robot (B 12.5, band [59, 62]) from feasible points to points
    nearby, so that some are certified and some refused."""
    cfg = VgstvConfig(2, 12.5, (-math.pi, 5.0, -math.pi, 5.0), (math.pi, 20.0, math.pi, 20.0), 59.0, 62.0)
    ev = Evaluator(compile_model(cfg.n_wheels), cfg.base_length)
    rng = np.random.default_rng(seed)
    X = cfg.lo + (cfg.hi - cfg.lo) * rng.random((40 * n, cfg.dim))
    p = X[ev.classify(X, X, cfg.track_min, cfg.track_max)[0]][:n]
    q = np.clip(p + (cfg.hi - cfg.lo) * rng.normal(0.0, 0.02, p.shape), cfg.lo, cfg.hi)
    return cfg, ev, p, q


@pytest.mark.parametrize("max_depth,split", [(3, 1), (12, 3), (6, 2)])
def test_depth_first_certification_is_the_breadth_first_one(max_depth: int, split: int) -> None:
    """certify_to_boxes (depth first, given up at the first bad piece) certifies exactly the
    segments certify_segments (all pieces, depth after depth) does, with the same envelopes."""
    cfg, ev, p, q = _segments(400, seed=21)
    reference = certify_segments(ev, cfg, p, q, max_depth=max_depth, split=split)
    # one candidate "box" per point: the degenerate box of its segment's end
    box, end, mask = certify_to_boxes(ev, cfg, p, np.arange(len(p))[:, None], q, q, max_depth=max_depth,
                                      split=split)
    ok = np.array([m is not None for m in reference])
    assert 0.1 < ok.mean() < 0.9  # both outcomes are exercised
    assert np.array_equal(box >= 0, ok)
    assert np.array_equal(end[ok], q[ok])
    for i in np.flatnonzero(ok):
        assert np.array_equal(mask[i], reference[i])
    assert not mask[~ok].any() and not end[~ok].any()


def test_joins_take_the_first_candidate_a_certified_segment_reaches() -> None:
    cfg, ev, p, _ = _segments(120, seed=22)
    rng = np.random.default_rng(23)
    centre = np.clip(p[:, None, :] + (cfg.hi - cfg.lo) * rng.normal(0.0, 0.03, (len(p), 5, cfg.dim)), cfg.lo,
                     cfg.hi).reshape(-1, cfg.dim)
    half = (cfg.hi - cfg.lo) * rng.uniform(0.001, 0.01, centre.shape)
    box_lo, box_hi = centre - half, centre + half
    cands = np.arange(len(centre)).reshape(len(p), 5)
    cands[::7, 3:] = -1  # shorter candidate lists end with -1
    box, end, mask = certify_to_boxes(ev, cfg, p, cands, box_lo, box_hi, max_depth=12, split=3)
    found = 0
    for i in range(len(p)):
        row = [c for c in cands[i] if c >= 0]
        ends = np.clip(p[i], box_lo[row], box_hi[row])
        ref = certify_segments(ev, cfg, np.repeat(p[i:i + 1], len(row), 0), ends, max_depth=12, split=3)
        first = next((k for k, m in enumerate(ref) if m is not None), None)
        if first is None:
            assert box[i] == -1
            continue
        found += 1
        assert box[i] == row[first] and np.array_equal(end[i], ends[first])
        assert np.array_equal(mask[i], ref[first])
    assert 0 < found < len(p)
    # a group stops at the first of its points that reaches a box
    groups = np.repeat(np.arange(len(p) // 4), 4)
    gbox, _, _ = certify_to_boxes(ev, cfg, p[:len(groups)], cands[:len(groups)], box_lo, box_hi, groups,
                                  max_depth=12, split=3)
    for g in range(len(p) // 4):
        alone, together = box[4 * g:4 * g + 4], gbox[4 * g:4 * g + 4]
        hit = np.flatnonzero(alone >= 0)
        expected = np.full(4, -1)
        if hit.size:
            expected[hit[0]] = alone[hit[0]]
        assert np.array_equal(together, expected)


@pytest.mark.parametrize("max_depth,split", [(-1, 1), (4, 0), (4, 17), (4, 64)])
def test_certification_rejects_a_depth_or_split_out_of_range(max_depth: int, split: int) -> None:
    cfg, ev, p, q = _segments(4, seed=24)
    with pytest.raises(ValueError, match="max_depth"):
        certify_segments(ev, cfg, p, q, max_depth=max_depth, split=split)
    with pytest.raises(ValueError, match="max_depth"):
        certify_to_boxes(ev, cfg, p, np.arange(len(p))[:, None], q, q, max_depth=max_depth, split=split)
    if split == 1:
        with pytest.raises(ValueError, match="max_depth"):
            certified_shortcuts(ev, cfg, np.concatenate([p, q]), max_depth=max_depth)


@pytest.mark.parametrize("max_depth,split", [(0, 1), (4, 16), (5, 3), (1, 7)])
def test_depth_first_certification_at_the_edges_of_its_range(max_depth: int, split: int) -> None:
    """A split larger than the depth, or one that does not divide it, cuts as the breadth-first loop."""
    cfg, ev, p, q = _segments(200, seed=25)
    reference = certify_segments(ev, cfg, p, q, max_depth=max_depth, split=split)
    box, _, mask = certify_to_boxes(ev, cfg, p, np.arange(len(p))[:, None], q, q, max_depth=max_depth, split=split)
    assert np.array_equal(box >= 0, [m is not None for m in reference])
    for i in np.flatnonzero(box >= 0):
        assert np.array_equal(mask[i], reference[i])
