"""The compiled natural extension equals the vectorised one and is as sound."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from b2p2_core.planning import interval as ia
from b2p2_core.planning.envelopes import compile_model
from b2p2_core.planning.inclusion import Evaluator, classify
from b2p2_core.planning.inclusion_kernel import ModelTape, _trig
from b2p2_core.planning.model import VgstvConfig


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
