"""Routes pulled taut in their chain of boxes (:mod:`b2p2_core.planning.taut`)."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

import b2p2_core.planning.graph as graph_module
from b2p2_core.planning.model import VgstvConfig
from b2p2_core.planning.paving import cached_pave
from b2p2_core.planning.planner import Planner
from b2p2_core.planning.taut import pull_taut

MOVES = np.vstack([np.eye(3, dtype=int), -np.eye(3, dtype=int)])


def corridor(rng, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A self-avoiding walk of unit cubes; the polyline start -> face centres -> goal, and the
    cube of each segment (lo, hi)."""
    cells = [np.zeros(3, dtype=int)]
    seen = {(0, 0, 0)}
    while len(cells) <= steps:
        options = [cells[-1] + m for m in MOVES if tuple(cells[-1] + m) not in seen]
        if not options:
            break
        c = options[rng.integers(len(options))]
        cells.append(c)
        seen.add(tuple(c))
    cells_a = np.array(cells, dtype=float)
    pts = [cells_a[0] + rng.uniform(0.05, 0.95, 3)]
    pts += [0.5 * (a + b) + 0.5 for a, b in zip(cells_a[:-1], cells_a[1:])]  # face centres
    pts.append(cells_a[-1] + rng.uniform(0.05, 0.95, 3))
    return np.array(pts), cells_a, cells_a + 1.0


def in_union(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.any(np.all((x[:, None, :] >= lo[None] - 1e-12) & (x[:, None, :] <= hi[None] + 1e-12), axis=2), axis=1)


def test_a_straight_corridor_is_pulled_to_one_segment() -> None:
    lo = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    P = np.array([[0.2, 0.3], [1.0, 0.5], [2.0, 0.5], [2.9, 0.6]])
    assert pull_taut(P, lo, lo + 1.0, np.zeros(3, dtype=bool), 1e-9).tolist() == [0, 3]


def test_the_inner_corner_of_an_l_is_never_cut() -> None:
    lo = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    t = np.linspace(0.0, 1.0, 201)[:, None]
    # start -> goal through the corner (1, 1) itself; start -> goal out through the top of A
    for goal in ([1.9, 1.9], [1.1, 1.9]):
        P = np.array([[0.1, 0.1], [1.0, 0.5], [1.5, 1.0], goal])
        kept = pull_taut(P, lo, lo + 1.0, np.zeros(3, dtype=bool), 1e-9).tolist()
        assert kept in ([0, 1, 3], [0, 2, 3], [0, 1, 2, 3])
        for a, b in zip(kept[:-1], kept[1:]):
            assert in_union(P[a] + t * (P[b] - P[a]), lo, lo + 1.0).all()


def test_a_fixed_segment_is_kept_and_never_crossed() -> None:
    lo = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    P = np.array([[0.2, 0.5], [1.0, 0.5], [2.0, 0.5], [3.0, 0.5], [3.8, 0.5]])
    fixed = np.array([False, True, False, False])
    assert pull_taut(P, lo, lo + 1.0, fixed, 1e-9).tolist() == [0, 1, 2, 4]


@pytest.mark.parametrize("seed", range(40))
def test_every_pulled_segment_stays_in_the_corridor(seed: int) -> None:
    rng = np.random.default_rng(seed)
    P, lo, hi = corridor(rng, 30)
    kept = pull_taut(P, lo, hi, np.zeros(len(lo), dtype=bool), 1e-9)
    assert kept[0] == 0 and kept[-1] == len(P) - 1 and np.all(np.diff(kept) > 0)
    t = np.linspace(0.0, 1.0, 401)[:, None]
    for a, b in zip(kept[:-1], kept[1:]):
        x = P[a] + t * (P[b] - P[a])
        assert in_union(x, lo[a:b], hi[a:b]).all(), (seed, a, b)


def test_straight_runs_of_a_corridor_lose_their_waypoints() -> None:
    n_in, n_out = 0, 0
    for seed in range(20):
        P, lo, hi = corridor(np.random.default_rng(seed), 30)
        n_in += len(P)
        n_out += len(pull_taut(P, lo, hi, np.zeros(len(lo), dtype=bool), 1e-9))
    assert n_out < 0.8 * n_in


def covered_exactly(p: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether the segment p -> q lies in the union of the closed boxes (rational arithmetic)."""
    P, Q = [Fraction(float(v)) for v in p], [Fraction(float(v)) for v in q]
    spans = []
    for blo, bhi in zip(lo, hi):
        t0, t1 = Fraction(0), Fraction(1)
        for pj, qj, lj, hj in zip(P, Q, map(Fraction, map(float, blo)), map(Fraction, map(float, bhi))):
            dj = qj - pj
            if dj == 0:
                if not lj <= pj <= hj:
                    t0, t1 = Fraction(1), Fraction(0)
                continue
            a, b = (lj - pj) / dj, (hj - pj) / dj
            t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
        if t0 <= t1:
            spans.append((t0, t1))
    reach = Fraction(0)
    for t0, t1 in sorted(spans):
        if t0 > reach:
            return False
        reach = max(reach, t1)
    return reach >= 1


WRAP2 = VgstvConfig(2, 10.0, (-math.pi, 5, -math.pi, 5), (math.pi, 20, math.pi, 20), 55.0, 62.0, name="two")


def test_taut_routes_of_a_wrapped_two_stage_paving_stay_in_their_boxes_exactly(tmp_path, monkeypatch) -> None:
    """Real routes (full turns unwrapped, bridges, boxes of every size): every shortcut that
    pull_taut keeps lies in the union of the boxes it replaces, checked in rational arithmetic."""
    pl = Planner(cached_pave(WRAP2, 1 / 32, directory=tmp_path, progress=False))
    calls = []

    def recording(points, lo, hi, fixed, margin, **kw):
        kept = pull_taut(points, lo, hi, fixed, margin, **kw)
        calls.append((np.array(points), np.array(lo), np.array(hi), np.array(fixed), kept))
        return kept

    monkeypatch.setattr(graph_module, "pull_taut", recording)
    g = pl.graph
    rng = np.random.default_rng(4)
    big = np.flatnonzero(g.component == int(np.argmax(g.component_sizes)))
    boxes = rng.choice(big, 30)
    pairs = list(rng.uniform(g.lo[boxes], g.hi[boxes]).reshape(15, 2, -1))
    # and pairs on either side of q1 = +-pi, whose shortest routes go round through the wrap
    near, far = big[g.centre[big, 0] > 2.6], big[g.centre[big, 0] < -2.6]
    for s_box, g_box in zip(rng.choice(near, 15), rng.choice(far, 15)):
        pairs.append((rng.uniform(g.lo[s_box], g.hi[s_box]), rng.uniform(g.lo[g_box], g.hi[g_box])))
    planned = [pl.plan(s, e) for s, e in pairs]
    assert all(r.ok for r in planned) and len(calls) == 30
    shortcuts = wrapped = 0
    for P, lo, hi, fixed, kept in calls:
        wrapped += bool(np.any(np.abs(P[:, WRAP2.periodic]) > math.pi + 1e-9))
        for a, b in zip(kept[:-1], kept[1:]):
            if b - a == 1 and fixed[a]:
                continue  # a bridge: certified on its own
            assert not fixed[a:b].any()
            assert covered_exactly(P[a], P[b], lo[a:b], hi[a:b]), (a, b)
            shortcuts += b - a > 1
    assert shortcuts > 100 and wrapped > 0
