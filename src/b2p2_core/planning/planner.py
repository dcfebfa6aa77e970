"""Planner facade: a configuration + start + goal -> a guaranteed joint path or an error code.

All joint vectors here are in model coordinates q (see :mod:`.model`); the ROS node and
the CLI convert joint values with ``VgstvConfig.from_joint`` / ``to_joint``.
"""

from __future__ import annotations

import enum
import itertools
import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .boxes import edge_components
from .certify import certified_shortcuts, certify_segments, certify_to_boxes
from .configs import b2p2_config
from .envelopes import compile_model
from .graph import BoxGraph, _all_pairs_kernel, _table_chain
from .inclusion import Evaluator
from .model import TWO_PI, VgstvConfig
from .paving import Paving, face_adjacency, pave

#: inner + undetermined boxes up to which a separation is checked (face adjacency: ~10 µs a box)
CLOSURE_MAX_BOXES = 500_000
#: joins of a start or goal outside the inner boxes: pieces down to 2^-12 of a segment, 8 per round
JOIN_DEPTH, JOIN_SPLIT = 12, 3
#: a wheel triple whose orientation |cross| is below this x (robot size)^2 counts as collinear
ORIENTATION_TOL = 1e-9


class PlanError(enum.IntEnum):
    """Mirror of b2p2_msgs/srv/PlanPath error codes."""

    OK = 0
    MALFORMED_REQUEST = 1
    START_OUTSIDE = 2
    GOAL_OUTSIDE = 3
    DIFFERENT_COMPONENTS = 4
    INTERNAL_ERROR = 5
    PAVING_IN_PROGRESS = 6


@dataclass
class PlanResult:
    code: PlanError
    message: str
    points: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))  # (K, 2n) q, unwrapped
    envelopes: list[str] = field(default_factory=list)  # per waypoint
    segment_masks: NDArray[np.bool_] = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))  # (K-1, nH)
    envelope_names: tuple[str, ...] = ()
    boxes: list[int] = field(default_factory=list)
    cost: float = 0.0
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.code == PlanError.OK


class Entry(NamedTuple):
    """How a path enters the box graph from a point q."""

    boxes: NDArray[np.int64]  # boxes to enter (none: q cannot be joined)
    polyline: NDArray[np.float64]  # (k, 2n): q, ..., a point of the boxes (just q inside an inner box)
    masks: NDArray[np.bool_]  # (k - 1, nH): possible envelopes of each certified segment


class Planner:
    """Holds one paving + graph per configuration and answers path queries."""

    def __init__(self, paving: Paving, cluster_size: int = 16) -> None:
        self.paving = paving
        self.config = paving.config
        self._closure: NDArray[np.int64] | None = None  # see closure_components
        self.graph = BoxGraph(paving, cluster_size)
        self.model = compile_model(self.config.n_wheels, bool(paving.stats.get("forbid_crossing", False)))
        self.evaluator = Evaluator(self.model, self.config.base_length)
        nw = self.config.n_wheels
        self._triples = tuple(np.array(t, dtype=np.int64) for t in zip(*itertools.combinations(range(nw), 3)))
        self._hull_sizes = np.array([len(e.order) for e in self.model.envelopes])  # wheels of each envelope
        self._pattern_names: dict[bytes, str] = {}  # see envelopes_at
        self._names = self.model.names
        self._periodic_dims = np.flatnonzero(self.config.periodic).tolist()

    # -- helpers
    def reduce(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Wrap periodic angles into the domain: (reduced q, offset added back to the output)."""
        if not self._periodic_dims:
            return q, np.zeros_like(q)
        lo, hi = self.config.lower, self.config.upper
        r = q.copy()
        for j in self._periodic_dims:
            v = float(q[j]) - math.floor((float(q[j]) - lo[j]) / TWO_PI) * TWO_PI
            r[j] = v - TWO_PI if v > hi[j] else v
        return r, q - r

    def point_status(self, q: NDArray[np.float64]) -> str:
        """'feasible', 'infeasible' or 'undetermined' (rigorous point evaluation)."""
        inner, outer, _ = self.evaluator.classify(q[None], q[None], self.config.track_min, self.config.track_max)
        return "feasible" if inner[0] else ("infeasible" if outer[0] else "undetermined")

    def envelopes_at(self, P: NDArray[np.float64]) -> list[str]:
        """Envelope of the convex hull at each point (batch).

        Where no three wheels are nearly collinear, the hull (its wheels and their order) is a
        function of the orientations of all wheel triples, so the name is looked up by that
        pattern, learnt once per pattern from the rigorous evaluation. Elsewhere, the rigorous
        point evaluation: the one envelope not excluded at the point, or at a degenerate point
        (a wheel on a hull edge, several envelopes possible) the one with fewest wheels, i.e.
        the strict hull."""
        P = np.ascontiguousarray(np.atleast_2d(P), dtype=float)
        positive, clear = _orientations(P, float(self.config.base_length), *self._triples, ORIENTATION_TOL)
        keys = [row.tobytes() for row in np.packbits(positive, axis=1)]
        out = [self._pattern_names.get(key, "") if c else "" for key, c in zip(keys, clear.tolist())]
        todo = [r for r, name in enumerate(out) if not name]
        if todo:
            ev = self.evaluator.evaluate(P[todo], P[todo])
            names = self.model.names
            choice = np.where(ev.excluded, 1 << 20, self._hull_sizes[None, :]).argmin(axis=1)
            n_possible = (~ev.excluded).sum(axis=1)
            for r, c, n in zip(todo, choice.tolist(), n_possible.tolist()):
                out[r] = names[c] if n else ""
                if n == 1 and clear[r]:
                    self._pattern_names[keys[r]] = out[r]
        return out

    def closure_components(self) -> NDArray[np.int64] | None:
        """For each inner box, the connected component of the inner and undetermined boxes
        together (face adjacency); None where that is not a proof (a paving that is not one
        partition: the merged per-envelope contractor pavings) or too large to compute here.

        Why face adjacency proves a separation: the paving partitions the domain into closed
        boxes, and every point of an excluded box is proven infeasible. A feasible path lies in
        the union of the inner and undetermined boxes; where it passes from one to another
        through a point where they only touch at an edge or a corner, the boxes around that
        point are excluded (then the point is infeasible: no path passes) or kept (then a chain
        of face contacts joins the two boxes). So two inner boxes in different components of
        this graph have no feasible path between them, at any precision."""
        if self._closure is None:
            p = self.paving
            n = p.size + p.boundary_lo.shape[0]
            if p.stats.get("method", "sivia") != "sivia" or n > CLOSURE_MAX_BOXES:
                self._closure = np.zeros(0, dtype=np.int64)
            else:
                cfg = self.config
                lo, hi = np.concatenate([p.lo, p.boundary_lo]), np.concatenate([p.hi, p.boundary_hi])
                cuts = np.rint(np.log2((cfg.hi - cfg.lo) / (hi - lo))).astype(np.int16)
                edges = face_adjacency(lo, cuts, cfg.lo, cfg.hi, cfg.periodic)
                self._closure = edge_components(n, edges)[:p.size]
        return self._closure if self._closure.size else None

    def _separation(self, sb: NDArray[np.int64], gb: NDArray[np.int64]) -> str:
        """Why start boxes ``sb`` and goal boxes ``gb`` have no path: proven, or not found here."""
        closure = self.closure_components()
        if closure is None:
            return (f"no path found at this resolution (epsilon {self.paving.epsilon}); a separation is not "
                    f"checked for this paving ({self.paving.size + self.paving.boundary_lo.shape[0]} boxes, "
                    f"method {self.paving.stats.get('method', 'sivia')})")
        if not set(closure[sb].tolist()) & set(closure[gb].tolist()):
            return ("proven disconnected: no chain of feasible or undetermined boxes joins them, and every other "
                    "box of the domain is proven infeasible, so no feasible path exists at any precision")
        return (f"no path found at this resolution (epsilon {self.paving.epsilon}): undetermined boxes join "
                "their components, so a path may exist; a finer epsilon may find it")

    def _into_boxes(self, P: NDArray[np.float64], k: int, groups: NDArray[np.int64] | None = None
                    ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
        """For each point of ``P``: the nearest of its k nearest inner boxes that a certified
        straight segment reaches (at the box's closest point), -1 if none; that entry point; the
        segment's mask. With ``groups`` (an id per point, consecutive points sharing one), each
        group takes the first of its points that reaches a box, and its other points get -1."""
        g = self.graph
        return certify_to_boxes(self.evaluator, self.config, P, g.nearest_many(P, k), g.lo, g.hi, groups,
                                max_depth=JOIN_DEPTH, split=JOIN_SPLIT)

    def _joins(self, Q: NDArray[np.float64], k: int = 8) -> list[Entry | None]:
        """For each point q of ``Q`` (not in an inner box), a certified polyline into an inner box,
        or None. First straight to the closest point of one of its k nearest boxes; else through a
        via point: up to 64 points drawn in the box of a tenth of the domain around q (seeded by
        q), kept where a straight segment from q is certified, and joined from there the same way.
        All points share each certification."""
        ev, cfg = self.evaluator, self.config
        box, end, mask = self._into_boxes(Q, k)
        out: list[Entry | None] = [
            Entry(box[i:i + 1], np.stack([Q[i], end[i]]), mask[i:i + 1]) if box[i] >= 0 else None
            for i in range(len(Q))]
        rest = [i for i, o in enumerate(out) if o is None]
        if not rest:
            return out
        vias = []
        for i in rest:
            rng = np.random.default_rng(np.frombuffer(Q[i].tobytes(), dtype=np.uint32).tolist())
            vias.append(np.clip(Q[i] + (rng.random((64, cfg.dim)) * 2 - 1) * 0.1 * (cfg.hi - cfg.lo), cfg.lo, cfg.hi))
        V = np.concatenate(vias)
        feasible = ev.classify(V, V, cfg.track_min, cfg.track_max)[0].reshape(len(rest), 64)
        owner = np.repeat(np.array(rest), 64)[feasible.ravel()]
        V = V[feasible.ravel()]
        first = certify_segments(ev, cfg, Q[owner], V, max_depth=JOIN_DEPTH, split=JOIN_SPLIT, groups=owner,
                                 enough=8)
        reached: dict[int, list[tuple[NDArray[np.float64], NDArray[np.bool_]]]] = {i: [] for i in rest}
        for i, v, m in zip(owner.tolist(), V, first):
            if m is not None and len(reached[i]) < 8:
                reached[i].append((v, m))
        second = []  # via points that are not in an inner box themselves
        for i in rest:
            for v, m in reached[i]:
                located = self.graph.locate(v)
                if located.size:
                    out[i] = Entry(located[:1], np.stack([Q[i], v]), m[None])
                    break
            else:
                second += [(i, v, m) for v, m in reached[i]]
        if second:
            box, end, mask = self._into_boxes(np.array([v for _, v, _ in second]), k,
                                              np.array([i for i, _, _ in second]))
            for r, (i, v, m1) in enumerate(second):
                if out[i] is None and box[r] >= 0:
                    out[i] = Entry(box[r:r + 1], np.stack([Q[i], v, end[r]]), np.stack([m1, mask[r]]))
        return out

    def _entries(self, Q: NDArray[np.float64]) -> list[Entry]:
        """For each point q of ``Q``: the boxes to enter the graph from q, and the certified
        polyline from q to a point in them (just q when q is in an inner box); no boxes if q
        cannot be joined."""
        g = self.graph
        nh = len(self._names)
        out = [Entry(g.locate(q), q[None], np.zeros((0, nh), dtype=bool)) for q in Q]
        outside = [i for i, e in enumerate(out) if not e.boxes.size]
        if outside and g.n:
            for i, joined in zip(outside, self._joins(Q[outside])):
                if joined is not None:
                    out[i] = joined
        return out

    def plan(self, start: ArrayLike, goal: ArrayLike, algorithm: str = "astar", smooth: bool = False) -> PlanResult:
        t0 = time.perf_counter()
        cfg = self.config
        names = self._names
        try:
            s = np.asarray(start, dtype=float).ravel()
            g = np.asarray(goal, dtype=float).ravel()
        except (TypeError, ValueError) as exc:
            return PlanResult(PlanError.MALFORMED_REQUEST, f"start/goal not numeric: {exc}")
        if s.size != cfg.dim or g.size != cfg.dim:
            return PlanResult(PlanError.MALFORMED_REQUEST,
                              f"start and goal need {cfg.dim} values (got {s.size} and {g.size})")
        if not (np.isfinite(s).all() and np.isfinite(g).all()):
            return PlanResult(PlanError.MALFORMED_REQUEST, "start/goal contain NaN or infinity")
        if algorithm not in ("astar", "dijkstra"):
            return PlanResult(PlanError.MALFORMED_REQUEST, f"unknown algorithm {algorithm!r}")
        s, s_off = self.reduce(s)
        g, _ = self.reduce(g)
        for which, q, code in (("start", s, PlanError.START_OUTSIDE), ("goal", g, PlanError.GOAL_OUTSIDE)):
            out = np.flatnonzero((q < cfg.lo) | (q > cfg.hi))
            if out.size:
                return PlanResult(code, f"{which} outside the joint domain at q{out[0] + 1}")
        (sb, s_join, s_masks), (gb, g_join, g_masks) = self._entries(np.array([s, g]))
        if not sb.size:
            return PlanResult(PlanError.START_OUTSIDE,
                              f"start is not in the guaranteed constrained set (point is {self.point_status(s)})")
        if not gb.size:
            return PlanResult(PlanError.GOAL_OUTSIDE,
                              f"goal is not in the guaranteed constrained set (point is {self.point_status(g)})")
        comp = self.graph.component
        common = set(comp[sb].tolist()) & set(comp[gb].tolist())
        if not common:
            where = (f"start (component {sorted(set(comp[sb].tolist()))}) and goal (component "
                     f"{sorted(set(comp[gb].tolist()))})")
            return PlanResult(PlanError.DIFFERENT_COMPONENTS, f"{where}: {self._separation(sb, gb)}")
        c = min(common)
        sb = sb[comp[sb] == c]
        gb = gb[comp[gb] == c]
        inter = set(sb.tolist()) & set(gb.tolist())
        if inter:
            boxes = [min(inter)]
        else:
            boxes = self.graph.shortest(sb.tolist(), gb.tolist(), algorithm)
            if boxes is None:
                return PlanResult(PlanError.INTERNAL_ERROR, "no path found inside one component")
        route = self.graph.route(boxes, s_join[-1], g_join[-1])
        shift = route.points[-1] - g_join[-1]  # the route ends in the goal box's unwrapped frame
        P = np.concatenate([s_join[:-1], route.points, g_join[-2::-1] + shift])
        masks = np.concatenate([s_masks, route.segment_masks, g_masks[::-1]])
        if smooth and len(P) > 2:
            P, masks = self.smooth(P, masks)
        P = P + s_off
        envs = self.envelopes_at(P)
        cost = float(np.sum(np.linalg.norm(np.diff(P, axis=0) * self.graph.scale, axis=1)))
        return PlanResult(PlanError.OK, f"{len(P)} waypoints through {len(boxes)} boxes", P, envs,
                          masks, names, boxes, cost, time.perf_counter() - t0)

    def smooth(self, P: NDArray[np.float64], masks: NDArray[np.bool_]
               ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Greedy certified shortcuts (:func:`.certify.certified_shortcuts`) of the polyline P
        with its segment masks (K - 1, nH): from each kept waypoint, a far later one whose
        straight segment is certified (the farthest a galloping search finds); the polyline's
        own segments are kept where none is."""
        kept, cut, is_cut = certified_shortcuts(self.evaluator, self.config, P)
        return P[kept], np.where(is_cut[:, None], cut, masks[kept[:-1]])


@njit(cache=True, nogil=True)
def _orientations(P, base_length: float, ti, tj, tk, tol: float):
    """For each point of ``P`` (K, 2n): whether each wheel triple (ti, tj, tk) turns
    counter-clockwise (K, T), and whether every triple is clear of collinear (|cross| above
    ``tol`` (max |wheel coordinate| + base_length)^2) (K,). Wheel centres as
    :func:`.model.wheel_positions` (4.23)."""
    K, d = P.shape
    nw = d // 2 + 2
    T = ti.shape[0]
    positive = np.empty((K, T), dtype=np.bool_)
    clear = np.empty(K, dtype=np.bool_)
    x = np.empty(nw)
    y = np.empty(nw)
    for r in range(K):
        x[0] = y[0] = 0.0
        angle = 0.0
        length = base_length
        size = 0.0
        for w in range(1, nw):
            if w > 1:
                angle += P[r, 2 * (w - 2)]
                length = P[r, 2 * (w - 2) + 1]
            x[w] = x[w - 1] + length * np.cos(angle)
            y[w] = y[w - 1] + length * np.sin(angle)
            size = max(size, abs(x[w]), abs(y[w]))
        size += base_length
        bound = tol * size * size
        ok = True
        for t in range(T):
            i, j, k = ti[t], tj[t], tk[t]
            cross = (x[j] - x[i]) * (y[k] - y[i]) - (y[j] - y[i]) * (x[k] - x[i])
            positive[r, t] = cross > 0.0
            if not abs(cross) > bound:
                ok = False
        clear[r] = ok
    return positive, clear


def warm_up(queries: bool = True) -> None:
    """Load the compiled loops of a paving and, with ``queries``, of its queries (numba's disk
    cache; compiled on the first run after an install) on a 20-box paving of B2P2, so that the
    first real paving or query does not pay for them (~0.5 s)."""
    paving = pave(b2p2_config(), 1 / 16, progress=False)
    if not queries:
        return
    planner = Planner(paving)
    g = planner.graph
    if g.n:
        a, b = g.centre[0], g.centre[-1]
        planner.plan(a, b, smooth=True)
        planner.plan(0.5 * (a + g.lo[0]), 0.5 * (b + g.hi[-1]), algorithm="dijkstra")
        planner._joins(np.array([0.5 * (g.lo[0] + g.hi[0])]))
        g._hierarchical([0], [g.n - 1])  # the corridor search of graphs too large for a whole search
        one = np.zeros(1, dtype=np.int64)  # and its cluster chain from the all-pairs table
        _table_chain(*_all_pairs_kernel(np.zeros(2, dtype=np.int32), np.zeros(0, dtype=np.int32), np.zeros(0)), one, one)
        certified_shortcuts(planner.evaluator, planner.config, np.array([a, 0.5 * (a + b), b]))  # smoothing
        # the via points' certification (a start no straight segment joins)
        certify_segments(planner.evaluator, planner.config, a[None], b[None], groups=np.zeros(1, dtype=np.int64),
                         enough=1)


def trajectory_times(config: VgstvConfig, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Time from start of each waypoint, s: each segment at the slowest joint's speed limit."""
    v = np.asarray(config.joint_velocities or (1.0,) * config.dim, dtype=float)
    if len(points) < 2:
        return np.zeros(len(points))
    dt = np.max(np.abs(np.diff(points, axis=0)) / v, axis=1)
    return np.concatenate([[0.0], np.cumsum(dt)])

