"""Envelope enumeration (4.15, Algorithm 1) and characterisation (4.16-4.26)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from b2p2_core.planning.envelopes import (
    compile_model,
    enumerate_envelopes,
    envelope_count,
    envelope_name,
    thesis_table_4_2,
)
from b2p2_core.planning.inclusion import Evaluator
from b2p2_core.planning.model import VgstvConfig, convex_hull_order, hull_perimeter, wheel_positions


@pytest.mark.parametrize("wheels,count", [(3, 2), (4, 14), (5, 74), (6, 394)])
def test_envelope_counts(wheels: int, count: int) -> None:
    envs = enumerate_envelopes(wheels)
    assert len(envs) == count == envelope_count(wheels)
    assert len({envelope_name(e) for e in envs}) == count
    # no two envelopes are cyclic rotations of each other
    canon = {min(e[i:] + e[:i] for i in range(len(e))) for e in envs}
    assert len(canon) == count


def test_thesis_table_is_the_enumeration_minus_the_missed_combination() -> None:
    names = {envelope_name(e) for e in enumerate_envelopes(4)}
    thesis = set(thesis_table_4_2())
    assert len(thesis) == 12 and thesis <= names
    assert names - thesis == {"H134", "H143"}


def test_h134_is_a_real_posture() -> None:
    """The combination the thesis misses: wheel 2 inside the triangle of wheels 1, 3, 4."""
    cfg = VgstvConfig(2, 10.0, (-math.pi, 5, -math.pi, 5), (math.pi, 20, math.pi, 20), 0, 100)
    w = wheel_positions(cfg, [3 * math.pi / 4, 7 * math.sqrt(2), math.atan2(-13.5, 14.5) - 3 * math.pi / 4,
                              math.hypot(14.5, 13.5)])
    assert convex_hull_order(w) in ([0, 2, 3], [0, 3, 2])


def _point_envelopes(cfg: VgstvConfig, q: np.ndarray) -> list[str]:
    model = compile_model(cfg.n_wheels)
    e = Evaluator(model, cfg.base_length).evaluate(q[None], q[None])
    return [model.envelopes[h].name for h in np.flatnonzero(~e.excluded[0])], e


@pytest.mark.parametrize("stages", [1, 2, 3])
def test_characterisation_selects_the_true_hull(stages: int) -> None:
    """At random postures the envelope whose E_H >= 0 is the hull, and L_H is its perimeter."""
    rng = np.random.default_rng(stages)
    lo = [-math.pi, 5.0] * stages
    hi = [math.pi, 20.0] * stages
    cfg = VgstvConfig(stages, 10.0, tuple(lo), tuple(hi), 0.0, 1000.0)
    model = compile_model(cfg.n_wheels)
    for _ in range(200):
        q = rng.uniform(lo, hi)
        true = "H" + "".join(str(i + 1) for i in convex_hull_order(wheel_positions(cfg, q)))
        names, ev = _point_envelopes(cfg, q)
        # the point evaluation is an interval: a non-degenerate posture has exactly one envelope
        assert names == [true]
        h = model.index(true)
        assert ev.l_lo[0, h] <= hull_perimeter(cfg, q) <= ev.l_hi[0, h]
        assert ev.l_hi[0, h] - ev.l_lo[0, h] < 1e-9


def test_pentagram_needs_the_extra_constraints() -> None:
    """For a 5-wheel hull, consecutive left turns alone accept a pentagram order."""
    model = compile_model(5)
    names = model.names
    assert "H13524" in names
    e = model.envelopes[model.index("H13524")]
    assert "G+" in e.kinds and e.kinds.count("G") == 5


def test_flat_posture_is_in_both_one_stage_envelopes() -> None:
    cfg = VgstvConfig(1, 9.75, (-math.pi / 2, 15), (math.pi / 2, 20), 49, 50)
    names, ev = _point_envelopes(cfg, np.array([0.0, 15.1]))
    assert names == ["H123", "H132"]
    assert np.allclose(ev.l_lo[0], 2 * (9.75 + 15.1))
