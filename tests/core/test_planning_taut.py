"""Routes pulled taut in their chain of boxes; early-stopping certification; fast envelope names."""

from __future__ import annotations

import numpy as np
import pytest

from b2p2_core.planning.certify import certify_segments
from b2p2_core.planning.configs import load_robot_configs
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


@pytest.fixture(scope="module")
def two_stage(tmp_path_factory) -> Planner:
    cfg, eps = load_robot_configs()["thesis_2stage"]
    return Planner(cached_pave(cfg, 1 / 32, directory=tmp_path_factory.mktemp("cache"), progress=False))


def test_a_group_stops_at_its_first_certified_segments(two_stage: Planner) -> None:
    pl = two_stage
    cfg, g = pl.config, pl.graph
    rng = np.random.default_rng(3)
    starts = cfg.lo + (cfg.hi - cfg.lo) * rng.random((12, cfg.dim))
    ends = np.concatenate([np.clip(s, g.lo[c], g.hi[c]) for s in starts for c in [g.nearest(s, 6)]])
    starts = np.repeat(starts, 6, axis=0)
    groups = np.repeat(np.arange(12), 6)
    full = certify_segments(pl.evaluator, cfg, starts, ends, max_depth=10, split=2)
    early = certify_segments(pl.evaluator, cfg, starts, ends, max_depth=10, split=2, groups=groups, enough=1)
    for f, e in zip(full, early):
        if e is not None:  # certified early: certified in full, with the same envelopes possible
            assert f is not None and np.array_equal(f, e)
    for grp in range(12):
        members = np.flatnonzero(groups == grp)
        if any(full[i] is not None for i in members):
            assert any(early[i] is not None for i in members)
    assert sum(e is not None for e in early) < sum(f is not None for f in full)


def test_envelope_names_equal_the_rigorous_point_evaluation(two_stage: Planner) -> None:
    pl = two_stage
    cfg = pl.config
    rng = np.random.default_rng(0)
    X = cfg.lo + (cfg.hi - cfg.lo) * rng.random((3000, cfg.dim))
    X[:20, 0::2] = 0.0  # every wheel on one line: degenerate, left to the rigorous evaluation
    X[20:40, 0::2] = rng.choice([0.0, np.pi / 2, -np.pi / 2], (20, cfg.dim // 2))
    ev = pl.evaluator.evaluate(X, X)
    sizes = np.array([len(e.order) for e in pl.model.envelopes])
    choice = np.where(ev.excluded, 1 << 20, sizes[None, :]).argmin(axis=1)
    expected = [pl.model.names[c] if ok else "" for c, ok in zip(choice, (~ev.excluded).any(axis=1))]
    got = [name for at in range(0, len(X), 60) for name in pl.envelopes_at(X[at:at + 60])]
    assert got == expected
    assert len(pl._pattern_names) > 1
