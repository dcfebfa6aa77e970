"""Guaranteed paths: random queries verified by the exact (mpmath) checker, error codes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra, shortest_path

from b2p2_core.planning.certify import certify_segments
from b2p2_core.planning.checker import ExactChecker
from b2p2_core.planning.configs import load_robot_configs
from b2p2_core.planning.graph import WHOLE_GRAPH_MAX_BOXES
from b2p2_core.planning.inclusion import classify
from b2p2_core.planning.model import VgstvConfig, hull_perimeter
from b2p2_core.planning.paving import cached_pave
from b2p2_core.planning.planner import PlanError, Planner

HALF_PI = math.pi / 2
ONE = VgstvConfig(1, 9.75, (-HALF_PI, 15.0), (HALF_PI, 20.0), 49.0, 50.0, name="fig421b")
TWO_COMP = VgstvConfig(1, 9.75, (-HALF_PI, 16.0), (HALF_PI, 20.0), 49.0, 50.0, name="fig421a")
WRAP = VgstvConfig(1, 9.75, (-math.pi, 5.0), (math.pi, 30.0), 49.0, 50.0, name="wrap")
TWO = VgstvConfig(2, 10.0, (-math.pi, 5, -math.pi, 5), (math.pi, 20, math.pi, 20), 55.0, 62.0, name="two")


@pytest.fixture(scope="module")
def planners(tmp_path_factory):
    d = tmp_path_factory.mktemp("cache")
    b2p2, eps = load_robot_configs()["b2p2"]
    cfgs = {"one": (ONE, 1 / 256), "twocomp": (TWO_COMP, 1 / 256), "wrap": (WRAP, 1 / 256), "two": (TWO, 1 / 32),
            "b2p2": (b2p2, eps)}
    return {k: Planner(cached_pave(c, e, directory=d, progress=False)) for k, (c, e) in cfgs.items()}


def random_inner_points(pl: Planner, rng, k: int, comp: int | None = None) -> np.ndarray:
    g = pl.graph
    pool = np.flatnonzero(g.component == (int(np.argmax(g.component_sizes)) if comp is None else comp))
    boxes = rng.choice(pool, k)
    return rng.uniform(g.lo[boxes], g.hi[boxes])


@pytest.mark.parametrize("name,queries", [("one", 25), ("wrap", 15), ("two", 12), ("b2p2", 15)])
def test_random_queries_are_verified_exactly(planners, name: str, queries: int) -> None:
    pl = planners[name]
    chk = ExactChecker(pl.config)
    rng = np.random.default_rng(hash(name) % 2**32)
    starts = random_inner_points(pl, rng, queries)
    goals = random_inner_points(pl, rng, queries)
    for i, (s, g) in enumerate(zip(starts, goals)):
        algorithm = ("astar", "dijkstra")[i % 2]
        res = pl.plan(s, g, algorithm, smooth=bool(i % 3 == 0))
        assert res.ok, res.message
        turns = np.round((res.points[-1] - g) / (2 * math.pi))  # the goal, up to whole turns of a joint
        assert np.allclose(res.points[0], s) and np.allclose(res.points[-1] - g, turns * 2 * math.pi)
        rep = chk.check_path(res.points, res.segment_masks, res.envelopes)
        assert rep.ok, rep.failures[:3]
        assert not chk.sample_hulls(res.points, per_segment=2)


def test_checker_rejects_a_straight_line_through_the_gap(planners) -> None:
    """Fig. 4.4: a direct line between two feasible postures can leave the band."""
    pl = planners["one"]
    chk = ExactChecker(pl.config)
    # q1 = ±1.15 at q2 = 17: P = 9.75 + 17 + sqrt(9.75² + 17² + 2·9.75·17·cos 1.15) = 49.54, inside [49, 50];
    # halfway, the flat posture q1 = 0 has P = 2 (9.75 + 17) = 53.5: the straight line leaves the band
    s, g = np.array([-1.15, 17.0]), np.array([1.15, 17.0])
    for q in (s, g):
        assert 49.0 < hull_perimeter(ONE, q) < 50.0
    assert pl.graph.locate(s).size and pl.graph.locate(g).size  # both in the paving's inner set
    assert hull_perimeter(ONE, 0.5 * (s + g)) == pytest.approx(53.5)
    rep = chk.check_path(np.array([s, g]), [np.ones(len(chk.names), bool)])
    assert not rep.ok
    # and a wrong envelope claim is caught too
    res = pl.plan(pl.graph.centre[0], pl.graph.centre[pl.graph.n - 1])
    assert res.ok
    wrong = [np.zeros(len(chk.names), bool) for _ in res.segment_masks]
    assert not chk.check_path(res.points, wrong).ok


def test_dijkstra_is_optimal_and_no_longer_than_astar(planners) -> None:
    """The whole-graph search ("dijkstra", an A* with an admissible heuristic) finds scipy's
    shortest distance; the corridor search ("astar") is never shorter."""
    pl = planners["two"]
    rng = np.random.default_rng(5)
    cost = lambda p: float(sum(pl.graph.csr[u, v] for u, v in zip(p[:-1], p[1:])))  # noqa: E731
    for s, g in zip(random_inner_points(pl, rng, 8), random_inner_points(pl, rng, 8)):
        bs, bg = pl.graph.locate(s), pl.graph.locate(g)
        a = pl.graph.shortest(list(bs), list(bg), "astar")
        d = pl.graph.shortest(list(bs), list(bg), "dijkstra")
        best = dijkstra(pl.graph.csr, directed=True, indices=list(bs), min_only=True)[bg].min()
        assert d[0] in bs and d[-1] in bg and a[0] in bs and a[-1] in bg
        assert all(pl.graph.csr[u, v] > 0 for u, v in zip(d[:-1], d[1:]))  # consecutive boxes are adjacent
        assert cost(d) == pytest.approx(best, rel=1e-12)
        assert cost(d) <= cost(a) + 1e-9


def test_the_cluster_table_gives_shortest_cluster_chains(planners) -> None:
    """The corridor's clusters from the all-pairs table: a chain of adjacent clusters from a source
    cluster to a target cluster, as short as the A* chain on the cluster graph."""
    g = planners["two"].graph
    assert g.n > WHOLE_GRAPH_MAX_BOXES and g._cluster_dist is not None
    rng = np.random.default_rng(11)
    length = lambda c: float(sum(g.cluster_csr[u, v] for u, v in zip(c[:-1], c[1:])))  # noqa: E731
    main = np.unique(g.cluster[g.component == int(np.argmax(g.component_sizes))])
    for _ in range(40):
        cs, ct = np.sort(rng.choice(main, 3, replace=False)), np.sort(rng.choice(main, 2, replace=False))
        chain, star = g._cluster_chain(cs, ct), g._cluster_astar(cs, ct)
        assert {chain[0], chain[-1]} & set(cs) and {chain[0], chain[-1]} & set(ct)
        assert all(g.cluster_csr[u, v] > 0 for u, v in zip(chain[:-1], chain[1:]))
        assert length(chain) == pytest.approx(length(star), rel=1e-5)
    want = shortest_path(g.cluster_csr, method="D", directed=True)
    assert np.allclose(g._cluster_dist, want, rtol=1e-6, atol=0) and np.isinf(g._cluster_dist).sum() == np.isinf(want).sum()


@pytest.mark.parametrize("name", ["two", "b2p2", "wrap"])
def test_nearest_boxes_are_the_k_closest_of_all(planners, name: str) -> None:
    """The cluster-pruned search finds the k boxes nearest to a point (distance to the closed box,
    scaled units), nearest first, ties lower index first, as a brute force over every box does;
    points inside boxes, outside them and on the domain's corners."""
    g = planners[name].graph
    cfg = planners[name].config
    rng = np.random.default_rng(3)
    pts = np.concatenate([cfg.lo + (cfg.hi - cfg.lo) * rng.random((60, cfg.dim)), g.centre[:5], cfg.lo[None],
                          cfg.hi[None], g.lo[:3]])  # g.lo: corners shared by several boxes (ties)
    got = g.nearest_many(pts, 8)
    for q, row in zip(pts, got):
        d2 = (((np.clip(q, g.lo, g.hi) - q) * g.scale) ** 2).sum(axis=1)
        want = np.lexsort((np.arange(g.n), d2))[:min(8, g.n)]
        assert np.allclose(d2[row], d2[want], rtol=0, atol=1e-15)
        assert np.all(np.diff(d2[row]) >= -1e-15)


def test_a_search_from_many_sources_finds_the_nearest_target(planners) -> None:
    """More sources than the search's first heap holds (64), some of them targets too."""
    pl = planners["two"]
    g = pl.graph
    main = np.flatnonzero(g.component == int(np.argmax(g.component_sizes)))
    sources, targets = main[:300].tolist(), main[-3:].tolist()
    best = dijkstra(g.csr, directed=True, indices=sources, min_only=True)[targets].min()
    for algorithm in ("astar", "dijkstra"):
        path = g.shortest(sources, targets, algorithm)
        assert path[0] in sources and path[-1] in targets
        assert float(sum(g.csr[u, v] for u, v in zip(path[:-1], path[1:]))) >= best - 1e-9
    assert g.shortest(sources, sources[-1:], "dijkstra") == sources[-1:]


def test_smoothing_shortens_and_keeps_the_guarantee(planners) -> None:
    pl = planners["two"]
    chk = ExactChecker(pl.config)
    rng = np.random.default_rng(7)
    s, g = random_inner_points(pl, rng, 2)
    raw = pl.plan(s, g, smooth=False)
    sm = pl.plan(s, g, smooth=True)
    assert raw.ok and sm.ok
    assert len(sm.points) <= len(raw.points) and sm.cost <= raw.cost + 1e-9
    assert chk.check_path(sm.points, sm.segment_masks, sm.envelopes).ok


def test_error_codes(planners) -> None:
    pl = planners["twocomp"]
    g = pl.graph
    assert g.n_components == 2
    a = g.centre[np.flatnonzero(g.component == 0)[0]]
    b = g.centre[np.flatnonzero(g.component == 1)[0]]
    assert pl.plan(a, b).code == PlanError.DIFFERENT_COMPONENTS
    assert pl.plan([0.0, 17.0], b).code == PlanError.START_OUTSIDE  # flat: L = 53.5
    assert pl.plan(a, [0.0, 17.0]).code == PlanError.GOAL_OUTSIDE
    assert pl.plan(a, [0.0, 25.0]).code == PlanError.GOAL_OUTSIDE  # outside the joint domain
    assert pl.plan([1.0], b).code == PlanError.MALFORMED_REQUEST
    assert pl.plan([float("nan"), 17.0], b).code == PlanError.MALFORMED_REQUEST
    assert pl.plan(a, b, algorithm="bfs").code == PlanError.MALFORMED_REQUEST
    assert pl.plan(a, a).ok


def test_start_in_a_boundary_box_is_connected_by_a_certified_segment(planners) -> None:
    pl = planners["one"]
    p = pl.paving
    chk = ExactChecker(pl.config)
    rng = np.random.default_rng(3)
    done = 0
    for i in rng.permutation(p.boundary_lo.shape[0])[:400]:
        q = 0.5 * (p.boundary_lo[i] + p.boundary_hi[i])
        if pl.graph.locate(q).size or pl.point_status(q) != "feasible":
            continue
        res = pl.plan(q, pl.graph.centre[0])
        if res.code == PlanError.DIFFERENT_COMPONENTS:
            continue
        assert res.ok, res.message
        assert np.array_equal(res.points[0], q)
        assert chk.check_path(res.points, res.segment_masks, res.envelopes).ok
        done += 1
        if done == 5:
            break
    assert done == 5


def test_angles_given_outside_the_domain_are_wrapped(planners) -> None:
    pl = planners["wrap"]
    s = pl.graph.centre[0]
    g = pl.graph.centre[pl.graph.n // 2]
    res = pl.plan(s + np.array([2 * math.pi, 0.0]), g)
    assert res.ok and np.allclose(res.points[0], s + [2 * math.pi, 0.0])
    assert ExactChecker(pl.config).check_path(res.points, res.segment_masks, res.envelopes).ok


def test_b2p2_path_follows_joint_names_and_limits(planners) -> None:
    pl = planners["b2p2"]
    cfg = pl.config
    assert cfg.names == ("front_joint", "elongation_joint")
    from b2p2_core.robot import load_robot
    from b2p2_core.tension import tensioned_elongation

    r = load_robot()
    s = cfg.from_joint([-1.2, float(tensioned_elongation(r, -1.2))])
    g = cfg.from_joint([1.2, float(tensioned_elongation(r, 1.2))])
    res = pl.plan(s, g, smooth=True)
    assert res.ok, res.message
    joints = cfg.to_joint(res.points)
    assert np.all(joints[:, 1] >= r.elongation.lower) and np.all(joints[:, 1] <= r.elongation.upper)
    assert res.envelopes[0] == "H132" and res.envelopes[-1] == "H123"  # front down / front up


@pytest.mark.parametrize("name,queries", [("b2p2", 200), ("two", 40)])
def test_trajectory_stamps_increase_and_joint_speeds_stay_within_the_limits(planners, name: str, queries: int):
    """Over many random paths: the time stamps the planner node sends (trajectory_times through
    split_seconds, as integer nanoseconds) never go back and advance on every segment that
    moves, and no joint goes faster than its velocity limit (the robot YAML's for b2p2)."""
    from b2p2_core.planning.planner import trajectory_times
    from b2p2_core.rostime import split_seconds

    pl = planners[name]
    limits = np.asarray(pl.config.joint_velocities or (1.0,) * pl.config.dim, dtype=float)
    if name == "b2p2":
        b2p2 = load_robot_configs()["b2p2"][0]
        assert tuple(limits) == tuple(b2p2.joint_velocities) and len(limits) == 2
    rng = np.random.default_rng(4242)
    starts, goals = random_inner_points(pl, rng, queries), random_inner_points(pl, rng, queries)
    segments = 0
    for s, g in zip(starts, goals):
        res = pl.plan(s, g, smooth=bool(rng.integers(2)))
        assert res.ok, res.message
        t = trajectory_times(pl.config, res.points)
        stamps = [split_seconds(float(v)) for v in t]
        assert all(0 <= nsec < 10**9 for _, nsec in stamps), stamps
        ns = np.array([sec * 10**9 + nsec for sec, nsec in stamps], dtype=np.int64)
        step = np.abs(np.diff(res.points, axis=0))
        moving = step.max(axis=1) > 0
        assert np.all(np.diff(ns) >= 0), (t, ns)
        assert np.all(np.diff(ns)[moving] > 0), (t, ns)
        dt = np.diff(ns)[moving] * 1e-9
        speed = step[moving] / dt[:, None]
        assert np.all(speed <= limits * (1 + 1e-6) + 1e-9), (speed.max(axis=0), limits)
        segments += int(moving.sum())
    assert segments > queries  # the paths had several segments each


def feasible_postures(pl: Planner, rng, k: int) -> np.ndarray:
    """k postures drawn uniformly over the domain and kept where the rigorous point test proves
    them feasible: most lie outside the inner boxes (the planner joins them by certified segments)."""
    cfg = pl.config
    out = np.zeros((0, cfg.dim))
    while len(out) < k:
        x = rng.uniform(cfg.lo, cfg.hi, (512, cfg.dim))
        feasible, _, _ = classify(pl.evaluator.evaluate(x, x), cfg.track_min, cfg.track_max)  # as point_status
        out = np.concatenate([out, x[feasible]])
    return out[:k]


@pytest.mark.parametrize("name,queries", [("one", 12), ("wrap", 12), ("two", 12), ("b2p2", 20)])
def test_feasible_postures_anywhere_are_joined_and_the_path_verified_exactly(planners, name: str,
                                                                              queries: int) -> None:
    pl = planners[name]
    chk = ExactChecker(pl.config)
    rng = np.random.default_rng(sum(map(ord, name)))
    pts = feasible_postures(pl, rng, 2 * queries)
    outside = sum(not pl.graph.locate(q).size for q in pts)
    assert outside > 0  # joins are exercised (most of the 2-stage robot's postures are outside)
    for s, g in zip(pts[0::2], pts[1::2]):
        res = pl.plan(s, g)
        assert res.ok, res.message
        rep = chk.check_path(res.points, res.segment_masks, res.envelopes)
        assert rep.ok, rep.failures[:3]


def test_a_group_stops_at_its_first_certified_segments(planners) -> None:
    pl = planners["two"]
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


@pytest.mark.parametrize("name", ["two", "b2p2"])
def test_envelope_names_equal_the_rigorous_point_evaluation(planners, name: str) -> None:
    pl = planners[name]
    cfg = pl.config
    rng = np.random.default_rng(0)
    X = cfg.lo + (cfg.hi - cfg.lo) * rng.random((3000, cfg.dim))
    X[:20, 0::2] = 0.0  # every wheel on one line: degenerate, left to the rigorous evaluation
    X[20:40, 0::2] = rng.choice([0.0, np.pi / 2, -np.pi / 2], (20, cfg.dim // 2))
    X[40:60, 0::2] = rng.choice([0.0, np.pi], (20, cfg.dim // 2)) + rng.choice([-1, 1], (20, cfg.dim // 2)) * 1e-12
    X[60:200] += np.where(cfg.periodic, 2 * np.pi * rng.integers(-3, 4, (140, cfg.dim)), 0.0)  # unwrapped
    ev = pl.evaluator.evaluate(X, X)
    sizes = np.array([len(e.order) for e in pl.model.envelopes])
    choice = np.where(ev.excluded, 1 << 20, sizes[None, :]).argmin(axis=1)
    expected = [pl.model.names[c] if ok else "" for c, ok in zip(choice, (~ev.excluded).any(axis=1))]
    got = [name for at in range(0, len(X), 60) for name in pl.envelopes_at(X[at:at + 60])]
    assert got == expected


def test_warm_up_loads_every_loop_a_query_calls() -> None:
    """In a fresh process, warm_up() leaves each compiled loop that a query calls from Python
    with a compiled version, so that the service's first queries load none from disk."""
    import subprocess
    import sys

    code = (
        "from b2p2_core.planning.planner import warm_up, _orientations\n"
        "from b2p2_core.planning import inclusion_kernel as k, graph as g, taut as t\n"
        "loops = (k.join_kernel, k.certify_kernel, k.shortcut_kernel, k.classify_boxes, g._astar_kernel,\n"
        "         g._route_chain, g._locate_kernel, g._nearest_boxes, g._table_chain,\n"
        "         g._all_pairs_kernel, t._pull_taut, _orientations)\n"
        "warm_up()\n"
        "print(' '.join(f.__name__ for f in loops if not f.signatures) or 'all')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "all", f"not loaded by warm_up: {out.stdout}"


def test_a_route_through_boxes_that_do_not_touch_is_refused(planners) -> None:
    g = planners["b2p2"].graph
    row = g.csr.indices[g.csr.indptr[0]:g.csr.indptr[1]]
    far = next(b for b in range(g.n - 1, 0, -1) if b not in row)
    with pytest.raises(ValueError, match="not adjacent"):
        g.route([0, far])
    with pytest.raises(ValueError, match="not adjacent"):
        g.route([g.n - 1, g.n - 1])  # a box is not its own neighbour (the last row of the adjacency)
    assert len(g.route([0, int(row[0])]).points) >= 2
