"""Paving of the constrained joint space (SIVIA over all envelopes, Algorithm 2), built
breadth-first in numpy batches, and its box adjacency graph.

Bisection is by relative width: every dimension is scaled by its domain width and a box is
cut in the dimension it has been cut least often (round robin), so every box is a dyadic
cell of the root domain and ``epsilon`` is a relative width: boxes whose largest relative
width is <= epsilon are not cut again (undetermined ones become *boundary* boxes).

Adjacency. Two closed boxes are adjacent when they share a (2n-1)-dimensional face patch:
positive overlap in all dimensions but one, contact in that one (inner boxes
fragment, so face contact must count). Angle dimensions that span a full turn wrap around.
Measured here, maintaining neighbour lists during bisection cost 3-5x the evaluation itself
(the frontier of undetermined boxes carries most of the edges), so the graph is built once
at the end with an exact spatial index on the dyadic grid: dyadic intervals are nested or
disjoint, so two boxes overlap in dimension j iff their indices agree at the coarser of the two
levels, and touch in dimension k iff one's upper face index equals the other's lower one.
For each pair of box-size classes and each dimension this is one sort-and-search join.
Shared faces are created by a single bisection and inherited, so the float bounds of two
adjacent boxes are bit-identical on their common face.
"""

from __future__ import annotations

import ast
import functools
import glob
import hashlib
import io
import math
import multiprocessing as mp
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zstandard
from numpy.typing import NDArray
from tqdm import tqdm

from ..blas_threads import one_blas_thread
from . import interval as ia
from .boxes import halve
from .bridges import Bridges, bridge_components
from .budget import DEFAULT_MAX_BYTES, DEFAULT_MAX_ENVELOPES, BudgetClock, PavingBudget
from .contractors import pave_envelope_contractors
from .envelopes import CompiledModel, compile_model, envelope_count
from .inclusion import Evaluator
from .model import VgstvConfig

PAVING_VERSION = 5
PENDING, INNER, OUTER, BOUNDARY, SPLIT = 0, 1, 2, 3, 4


@dataclass
class Paving:
    """Inner boxes (the guaranteed part of the constrained joint space) and their graph."""

    config: VgstvConfig
    epsilon: float
    contact: str
    lo: NDArray[np.float64]  # (N, 2n) inner boxes
    hi: NDArray[np.float64]
    possible: NDArray[np.bool_]  # (N, nH) envelopes not excluded on each box
    edges: NDArray[np.int64]  # (E, 2) adjacent inner boxes, i < j
    boundary_lo: NDArray[np.float64]  # undetermined boxes at the precision limit
    boundary_hi: NDArray[np.float64]
    envelope_names: tuple[str, ...]
    stats: dict = field(default_factory=dict)
    bridges: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))  # (B, 2)
    bridge_possible: NDArray[np.bool_] = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))  # (B, nH)

    @property
    def size(self) -> int:
        return int(self.lo.shape[0])

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the paving: an npz, zstd-compressed (numpy's zlib took longer than a 2-stage
        paving itself: its 2.3 million undetermined boxes make 160 MB raw, 18 MB here)."""
        c = self.config
        raw = io.BytesIO()
        np.savez(raw, version=PAVING_VERSION, lo=self.lo, hi=self.hi, possible=self.possible, edges=self.edges,
                 boundary_lo=self.boundary_lo, boundary_hi=self.boundary_hi, epsilon=self.epsilon,
                 contact=self.contact, envelope_names=np.array(self.envelope_names), key=c.key(),
                 stats=np.array(repr(self.stats)), bridges=self.bridges, bridge_possible=self.bridge_possible)
        Path(path).write_bytes(zstandard.ZstdCompressor(level=3).compress(raw.getbuffer()))

    @classmethod
    def load(cls, path: str | os.PathLike[str], config: VgstvConfig, epsilon: float | None = None) -> Paving:
        """Read a saved paving; ValueError if its format version, its configuration key or (when
        given) its precision differ from the expected ones (exact float comparison)."""
        try:
            raw = zstandard.ZstdDecompressor().decompress(Path(path).read_bytes())
        except zstandard.ZstdError as exc:
            raise ValueError(f"{path}: not a zstd-compressed paving: {exc}") from None
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            if int(z["version"]) != PAVING_VERSION or str(z["key"]) != config.key():
                raise ValueError(f"{path}: stale or foreign paving")
            if epsilon is not None and float(z["epsilon"]) != float(epsilon):
                raise ValueError(f"{path}: paving at epsilon {float(z['epsilon'])!r}, not {float(epsilon)!r}")

            return cls(config, float(z["epsilon"]), str(z["contact"]), z["lo"], z["hi"], z["possible"],
                       z["edges"], z["boundary_lo"], z["boundary_hi"],
                       tuple(str(s) for s in z["envelope_names"]), ast.literal_eval(str(z["stats"])),
                       z["bridges"], z["bridge_possible"])


def grid_indices(lo: NDArray[np.float64], cuts: NDArray[np.int16], root_lo, root_hi) -> NDArray[np.int64]:
    """Integer index of each box in each dimension at its own dyadic level."""
    scale = np.ldexp(1.0, cuts.astype(np.int64)) / (root_hi - root_lo)
    return np.rint((lo - root_lo) * scale).astype(np.int64)


def _cross_key(ix: NDArray[np.int64], levels: NDArray[np.int64], coarse: NDArray[np.int64], k: int,
               bits: int) -> NDArray[np.int64]:
    """Each box's indices on every axis but ``k``, brought to the ``coarse`` levels and packed
    into one integer (``bits`` per axis): boxes that can share a face across axis k have equal keys."""
    key = np.zeros(ix.shape[0], dtype=np.int64)
    for j in range(ix.shape[1]):
        if j != k:
            key = (key << bits) | (ix[:, j] >> (levels[j] - coarse[j]))
    return key


def face_adjacency(lo: NDArray[np.float64], cuts: NDArray[np.int16], root_lo, root_hi,
                   periodic: NDArray[np.bool_]) -> NDArray[np.int64]:
    """All face-adjacent pairs (i < j) of a set of dyadic boxes (see the module docstring)."""
    n, d = lo.shape
    if n == 0:
        return np.empty((0, 2), dtype=np.int64)
    idx = grid_indices(lo, cuts, root_lo, root_hi)
    cls_keys, cls = np.unique(cuts, axis=0, return_inverse=True)
    cls = cls.ravel()
    members = [np.flatnonzero(cls == c) for c in range(cls_keys.shape[0])]
    max_bits = int(cls_keys.max()) + 1
    out = []
    sorted_q: dict = {}  # (q, k, coarse levels, m) -> (order, sorted keys): shared by the p's
    sorted_p: dict = {}
    for p in range(cls_keys.shape[0]):
        for q in range(cls_keys.shape[0]):
            cp, cq = cls_keys[p].astype(np.int64), cls_keys[q].astype(np.int64)
            ip, iq = idx[members[p]], idx[members[q]]
            for k in range(d):
                g = np.minimum(cp, cq)
                m = max(cp[k], cq[k])
                pk = (p, k, tuple(int(g[j]) for j in range(d) if j != k), m)
                if pk not in sorted_p:
                    kp = _cross_key(ip, cp, g, k, max_bits)
                    fp = (ip[:, k] + 1) << (m - cp[k])
                    if periodic[k]:
                        fp = fp % (1 << m)
                    else:
                        fp = np.where(fp < (1 << m), fp, -1)
                    kp = (kp << (max_bits + 1)) | fp
                    op = np.argsort(kp)
                    sorted_p[pk] = (op, kp[op], fp[op] >= 0)
                op, spk, valid_s = sorted_p[pk]
                ck = (q, k, tuple(int(g[j]) for j in range(d) if j != k), m)
                if ck not in sorted_q:
                    kq = (_cross_key(iq, cq, g, k, max_bits) << (max_bits + 1)) | (iq[:, k] << (m - cq[k]))
                    order = np.argsort(kq)
                    sorted_q[ck] = (order, kq[order])
                order, sq = sorted_q[ck]
                left = np.searchsorted(sq, spk, side="left")
                right = np.searchsorted(sq, spk, side="right")
                cnt = np.where(valid_s, right - left, 0)
                tot = int(cnt.sum())
                if not tot:
                    continue
                src = np.repeat(op, cnt)
                offs = np.arange(tot) - np.repeat(np.cumsum(cnt) - cnt, cnt)
                dst = order[np.repeat(left, cnt) + offs]
                out.append(np.stack([members[p][src], members[q][dst]], axis=1))
    if not out:
        return np.empty((0, 2), dtype=np.int64)
    e = np.concatenate(out)
    e = e[e[:, 0] != e[:, 1]]
    e.sort(axis=1)
    code = np.unique(e[:, 0] * np.int64(n) + e[:, 1])
    return np.stack([code // n, code % n], axis=1)


def touching(lo_a, hi_a, lo_b, hi_b, root_lo, root_hi, periodic, contact: str = "face",
             same: NDArray[np.bool_] | None = None) -> NDArray[np.bool_]:
    """Vectorised adjacency test of box pairs (rows), with wrap-around in periodic dims."""
    mn = np.minimum(hi_a, hi_b)
    mx = np.maximum(lo_a, lo_b)
    pos = mn > mx
    zero = mn == mx
    if periodic.any():
        wrap = periodic & (((hi_a == root_hi) & (lo_b == root_lo)) | ((hi_b == root_hi) & (lo_a == root_lo)))
        zero = zero | (wrap & ~pos)
    ok = np.all(pos | zero, axis=1)
    if contact == "face":
        ok &= np.sum(zero & ~pos, axis=1) <= 1
    if same is not None and same.any():
        # a box touches itself only around a full turn
        full = np.any(periodic & (lo_a == root_lo) & (hi_a == root_hi), axis=1)
        ok = np.where(same, full, ok)
    return ok


def _sivia(config: VgstvConfig, f_lo, f_hi, f_cuts, min_cut: int, bias, forbid_crossing: bool, chunk: int,
           clock: BudgetClock, limit: int, bar=None) -> dict:
    """The breadth-first SIVIA loop from a frontier; returns the inner and boundary boxes.
    Raises :class:`PavingTooLarge` before more than ``limit`` boxes would be evaluated or when
    ``clock``'s time budget runs out (checked after every chunk)."""
    ia.assert_round_to_nearest()
    model = compile_model(config.n_wheels, forbid_crossing)
    ev = Evaluator(model, config.base_length)
    nh = len(model.envelopes)
    out = {"in_lo": [], "in_hi": [], "in_cuts": [], "in_poss": [], "bd_lo": [], "bd_hi": [],
           "evaluated": 0, "generations": 0, "t_eval": 0.0}
    n_inner = 0
    while f_lo.shape[0]:
        out["generations"] += 1
        m = f_lo.shape[0]
        clock.charge(m, limit)
        ta = time.perf_counter()
        inner = np.empty(m, dtype=bool)
        outer = np.empty(m, dtype=bool)
        poss = np.empty((m, nh), dtype=bool)
        for s in range(0, m, chunk):
            inner[s: s + chunk], outer[s: s + chunk], poss[s: s + chunk] = ev.classify(
                f_lo[s: s + chunk], f_hi[s: s + chunk], config.track_min, config.track_max)
            clock.check_time()
        out["evaluated"] += m
        out["t_eval"] += time.perf_counter() - ta
        und = ~inner & ~outer
        can_split = (f_cuts - bias).min(axis=1) < min_cut
        split = und & can_split
        bnd = und & ~can_split
        if inner.any():
            out["in_lo"].append(f_lo[inner])
            out["in_hi"].append(f_hi[inner])
            out["in_cuts"].append(f_cuts[inner])
            out["in_poss"].append(poss[inner])
            n_inner += int(np.count_nonzero(inner))
        if bnd.any():
            out["bd_lo"].append(f_lo[bnd])
            out["bd_hi"].append(f_hi[bnd])
        f_lo, f_hi, f_cuts = _bisect(f_lo[split], f_hi[split], f_cuts[split], bias)
        if bar is not None:
            bar.update(m)
            bar.set_postfix(gen=out["generations"], inner=n_inner, frontier=int(f_lo.shape[0]))
    return out


def _bisect(plo, phi, pc, bias):
    """Cut each box in its least-cut dimension (relative width, round robin)."""
    k = np.argmin(pc - bias, axis=1)
    rows = np.arange(plo.shape[0])
    _, h1, l2, _ = halve(plo, phi, k)
    f_lo = np.concatenate([plo, l2])
    f_hi = np.concatenate([h1, phi])
    pc = pc.copy()
    pc[rows, k] += 1
    return f_lo, f_hi, np.concatenate([pc, pc])


def mirror_permutation(model: CompiledModel) -> NDArray[np.intp]:
    """perm[h] = envelope of the mirror image (all angles negated) of envelope h's postures:
    the same wheels in reverse cyclic order."""
    idx = {e.order: h for h, e in enumerate(model.envelopes)}
    out = np.empty(len(model.envelopes), dtype=np.intp)
    for h, e in enumerate(model.envelopes):
        rev = (e.order[0],) + tuple(reversed(e.order[1:]))
        out[idx[rev]] = h  # mirrored box: possible[:, perm] puts H's flag at rev(H)
    return out


@one_blas_thread
def _worker(args):
    return _sivia(*args)


@one_blas_thread
def pave(config: VgstvConfig, epsilon: float, *, contact: str = "face", forbid_crossing: bool = False,
         progress: bool | None = None, chunk: int = 1 << 13, max_boxes: int = 20_000_000,
         angle_extra_cuts: int = 0, workers: int = 1, mirror: bool | None = None,
         extra_cuts: tuple[int, ...] | None = None, method: str = "sivia", max_seconds: float = math.inf,
         max_bytes: float = DEFAULT_MAX_BYTES, max_envelopes: int = DEFAULT_MAX_ENVELOPES) -> Paving:
    """SIVIA over all envelopes (Algorithm 2, union semantics), then the face graph.

    Budget (:mod:`.budget`): at most ``max_boxes`` boxes evaluated in total (lowered so that
    they fit in ``max_bytes``), ``max_seconds`` of wall time, ``max_envelopes`` envelopes;
    beyond, :class:`PavingTooLarge` is raised.

    ``method="contractors"``: instead, one paving per envelope by Algorithm 3 with the
    forward-backward contractors (:func:`pave_contractors`); boxes are then not dyadic cells.

    ``workers`` > 1 cuts the root into that many dyadic sub-boxes (the first bisections of the
    same schedule, so the result is identical) and paves them in forked processes.

    ``mirror`` (default: when every angle domain is symmetric, [-a, a]): negating all angles
    reflects the robot about the chassis line, which keeps the hull perimeter and reverses the
    envelope's order (H1234 <-> H1432), so the constrained set is symmetric. Only the half
    q1 >= 0 (the first bisection) is paved; the other half is its exact mirror image (negation
    is exact and midpoints commute with it, so the mirrored boxes are the grid cells direct
    paving would have made; a mirrored box is inner because the set is symmetric)."""
    ia.assert_round_to_nearest()
    if not 0 < epsilon < 1:
        raise ValueError("epsilon is a relative width in (0, 1)")
    if contact != "face":
        raise ValueError("only face contact is implemented by the adjacency index")
    budget = PavingBudget(max_boxes=max_boxes, max_seconds=max_seconds, max_bytes=max_bytes,
                          max_envelopes=max_envelopes)
    budget.check_envelopes(envelope_count(config.n_wheels), config.n_wheels)  # before compiling anything
    if method == "contractors":
        if forbid_crossing:
            raise ValueError("method='contractors' does not implement forbid_crossing")
        return pave_contractors(config, epsilon, mirror=mirror, budget=budget)
    if method != "sivia":
        raise ValueError(f"unknown paving method {method!r} (sivia, contractors)")
    t0 = time.perf_counter()
    clock = budget.start()
    model = compile_model(config.n_wheels, forbid_crossing)
    d, nh = config.dim, len(model.envelopes)
    limit = budget.box_limit(d, nh)
    chunk = max(256, min(chunk, (1 << 21) // nh))  # the evaluator's (chunk, nH) arrays stay ~16 MB
    root_lo, root_hi, periodic = config.lo, config.hi, config.periodic
    f_lo, f_hi = root_lo[None].copy(), root_hi[None].copy()
    f_cuts = np.zeros((1, d), dtype=np.int16)
    min_cut = int(np.ceil(np.log2(1.0 / epsilon)))  # split while 2^-min(cuts) > epsilon
    # angle dimensions may be cut `angle_extra_cuts` more times than lengths (anisotropic resolution)
    bias = np.zeros(d, dtype=np.int16)
    bias[0::2] = angle_extra_cuts
    if extra_cuts is not None:  # per dimension: cut dimension j extra_cuts[j] more times
        if len(extra_cuts) != d:
            raise ValueError(f"extra_cuts needs {d} values")
        bias = np.asarray(extra_cuts, dtype=np.int16)
    if progress is None:
        progress = os.isatty(2)
    if mirror is None:
        mirror = bool(np.all(root_lo[0::2] == -root_hi[0::2]))
    if mirror:
        # cut q1 at 0 first and keep the half q1 >= 0 (the schedule then goes on round robin)
        f_lo[0, 0] = 0.0
        f_cuts[0, 0] = 1
    if workers > 1:
        pre = 0
        while f_lo.shape[0] < workers and (f_cuts - bias).min() < min_cut - 1:
            f_lo, f_hi, f_cuts = _bisect(f_lo, f_hi, f_cuts, bias)
            pre += f_lo.shape[0] // 2

        parts = np.array_split(np.arange(f_lo.shape[0]), workers)
        parts = [p for p in parts if p.size]
        clock.charge(pre, limit)
        share = max(0, limit - clock.evaluated) // len(parts)  # the workers share what is left
        jobs = [(config, f_lo[p], f_hi[p], f_cuts[p], min_cut, bias, forbid_crossing, chunk,
                 BudgetClock(budget, clock.t0), share)
                for p in parts]
        with mp.get_context("fork").Pool(len(jobs)) as pool:
            results = pool.map(_worker, jobs)
        res = {k: [] for k in ("in_lo", "in_hi", "in_cuts", "in_poss", "bd_lo", "bd_hi")}
        for r in results:
            for k_ in res:
                res[k_].extend(r[k_])
        res["evaluated"] = sum(r["evaluated"] for r in results) + pre
        res["generations"] = max(r["generations"] for r in results) + int(np.log2(max(f_lo.shape[0], 1)))
        res["t_eval"] = max(r["t_eval"] for r in results)
    else:
        bar = None
        if progress:
            bar = tqdm(total=None, unit="box", desc=f"paving {config.name or 'robot'} eps={epsilon:g}",
                       leave=False, mininterval=0.5)
        try:
            res = _sivia(config, f_lo, f_hi, f_cuts, min_cut, bias, forbid_crossing, chunk, clock, limit, bar)
        finally:
            if bar is not None:
                bar.close()
    in_lo, in_hi, in_cuts, in_poss = res["in_lo"], res["in_hi"], res["in_cuts"], res["in_poss"]
    bd_lo, bd_hi = res["bd_lo"], res["bd_hi"]
    evaluated, generation, t_eval = res["evaluated"], res["generations"], res["t_eval"]
    if mirror:
        perm = mirror_permutation(model)
        ang = np.zeros(d, dtype=bool)
        ang[0::2] = True

        def flip(lo_, hi_):
            return np.where(ang, -hi_, lo_), np.where(ang, -lo_, hi_)

        for i in range(len(in_lo)):
            mlo, mhi = flip(in_lo[i], in_hi[i])
            in_lo.append(mlo)
            in_hi.append(mhi)
            in_cuts.append(in_cuts[i])
            in_poss.append(in_poss[i][:, perm])
        for i in range(len(bd_lo)):
            mlo, mhi = flip(bd_lo[i], bd_hi[i])
            bd_lo.append(mlo)
            bd_hi.append(mhi)

    tc = time.perf_counter()
    cat = lambda xs, shape, dt=float: np.concatenate(xs) if xs else np.empty(shape, dtype=dt)  # noqa: E731
    lo_in, hi_in = cat(in_lo, (0, d)), cat(in_hi, (0, d))
    cuts_in = cat(in_cuts, (0, d), np.int16)
    poss_in = cat(in_poss, (0, nh), bool)
    e = face_adjacency(lo_in, cuts_in, root_lo, root_hi, periodic)
    t_graph = time.perf_counter() - tc
    bridges, t_bridges = _bridge(config, model, lo_in, hi_in, e, clock)
    boundary_lo, boundary_hi = cat(bd_lo, (0, d)), cat(bd_hi, (0, d))
    stats = {"evaluated": int(evaluated), "inner": int(lo_in.shape[0]), "boundary": int(boundary_lo.shape[0]),
             "edges": int(e.shape[0]), "generations": generation, "seconds": time.perf_counter() - t0,
             "seconds_eval": t_eval, "seconds_graph": t_graph, "seconds_bridges": t_bridges,
             "bridges": int(bridges.pairs.shape[0]), "bridges_tried": bridges.tried, "method": "sivia",
             "contact": contact, "forbid_crossing": forbid_crossing, "angle_extra_cuts": angle_extra_cuts,
             "mirror": bool(mirror), "extra_cuts": [int(b) for b in bias]}
    return Paving(config, float(epsilon), contact, lo_in, hi_in, poss_in, e, boundary_lo, boundary_hi,
                  model.names, stats, bridges.pairs, bridges.possible)


def _bridge(config: VgstvConfig, model: CompiledModel, lo: NDArray[np.float64], hi: NDArray[np.float64],
            edges: NDArray[np.int64], clock: BudgetClock) -> tuple[Bridges, float]:
    """The certified bridges between the face components of the inner boxes, and their time (s);
    within the paving's time budget (:class:`PavingTooLarge` past it)."""
    t = time.perf_counter()
    bridges = bridge_components(config, Evaluator(model, config.base_length), lo, hi, edges,
                                deadline=clock.t0 + clock.budget.max_seconds)
    clock.check_time()
    return bridges, time.perf_counter() - t


def pave_envelope(config: VgstvConfig, envelope: str, epsilon: float, *, chunk: int = 1 << 13,
                  method: str = "inclusion"):
    """One CSP per envelope (4.28) solved as Algorithm 3. ``method="inclusion"``: the inclusion
    test as inner and outer contractor (a box proven in S_H is kept whole, a box proven outside is
    emptied), bisecting the rest by relative width on the dyadic grid. ``method="contractors"``:
    the forward-backward contractors of :mod:`.contractors` (non-dyadic boxes).
    Returns (inner_lo, inner_hi, boundary_count, evaluated)."""
    ia.assert_round_to_nearest()
    model = compile_model(config.n_wheels)
    h = model.index(envelope)
    if method == "contractors":

        lo, hi, blo, _bhi, n = pave_envelope_contractors(model, config.base_length, h, config.lo, config.hi,
                                                         config.track_min, config.track_max, epsilon)
        return lo, hi, int(blo.shape[0]), n
    if method != "inclusion":
        raise ValueError(f"unknown method {method!r} (inclusion, contractors)")
    ev = Evaluator(model, config.base_length)
    d = config.dim
    w = config.hi - config.lo
    lo, hi = config.lo[None].copy(), config.hi[None].copy()
    cuts = np.zeros((1, d), dtype=np.int16)
    min_cut = int(np.ceil(np.log2(1.0 / epsilon)))
    out_lo, out_hi = [], []
    boundary = evaluated = 0
    while lo.shape[0]:
        inner = np.empty(lo.shape[0], dtype=bool)
        outer = np.empty(lo.shape[0], dtype=bool)
        for s in range(0, lo.shape[0], chunk):
            inner[s:s + chunk], outer[s:s + chunk] = ev.envelope_csp(
                lo[s:s + chunk], hi[s:s + chunk], h, config.track_min, config.track_max)
        evaluated += lo.shape[0]
        out_lo.append(lo[inner])
        out_hi.append(hi[inner])
        und = ~inner & ~outer
        can = cuts.min(axis=1) < min_cut
        boundary += int(np.count_nonzero(und & ~can))
        sel = und & can
        lo, hi, cuts = lo[sel], hi[sel], cuts[sel]
        k = np.argmin(cuts, axis=1)
        rows = np.arange(lo.shape[0])
        _, hi1, lo2, _ = halve(lo, hi, k)
        cuts = cuts.copy()
        cuts[rows, k] += 1
        lo, hi, cuts = np.concatenate([lo, lo2]), np.concatenate([hi1, hi]), np.concatenate([cuts, cuts])
    del w
    return np.concatenate(out_lo), np.concatenate(out_hi), boundary, evaluated


def box_adjacency(lo: NDArray[np.float64], hi: NDArray[np.float64], root_lo, root_hi, periodic,
                  block: int = 256) -> NDArray[np.int64]:
    """Edges (i < j) between arbitrary closed boxes that overlap or share a face patch (positive
    overlap in all dimensions but at most one, where they touch); periodic dimensions spanning the
    whole domain wrap around. Sweep over the boxes sorted by their lower bound in dimension 0,
    brute force inside the window of possible partners."""
    n, d = lo.shape
    if n == 0:
        return np.empty((0, 2), dtype=np.int64)
    period = np.asarray(root_hi) - np.asarray(root_lo)
    # wrap: copies of the boxes on the upper face of a periodic dimension, shifted down one period
    ids, L, H = [np.arange(n)], [lo], [hi]
    for j in np.flatnonzero(np.asarray(periodic)):
        m = hi[:, j] == root_hi[j]
        if m.any():
            sl, sh = lo[m].copy(), hi[m].copy()
            sl[:, j] -= period[j]
            sh[:, j] = root_lo[j]  # touches the lower face exactly
            ids.append(np.flatnonzero(m))
            L.append(sl)
            H.append(sh)
    ids_a, La, Ha = np.concatenate(ids), np.concatenate(L), np.concatenate(H)
    order = np.argsort(La[:, 0], kind="stable")
    ids_a, La, Ha = ids_a[order], La[order], Ha[order]
    wmax = float(np.max(Ha[:, 0] - La[:, 0]))
    out = []
    for s in range(0, La.shape[0], block):
        a_lo, a_hi = La[s:s + block], Ha[s:s + block]
        j0 = int(np.searchsorted(La[:, 0], a_lo[:, 0].min() - wmax, side="left"))
        j1 = int(np.searchsorted(La[:, 0], a_hi[:, 0].max(), side="right"))
        b_lo, b_hi = La[j0:j1], Ha[j0:j1]
        ov = np.minimum(a_hi[:, None], b_hi[None]) - np.maximum(a_lo[:, None], b_lo[None])
        ok = np.all(ov >= 0.0, axis=2) & (np.sum(ov == 0.0, axis=2) <= 1)
        i, j = np.nonzero(ok)
        gi, gj = ids_a[s + i], ids_a[j0 + j]
        keep = gi != gj
        out.append(np.stack([np.minimum(gi, gj)[keep], np.maximum(gi, gj)[keep]], axis=1))
    e = np.concatenate(out) if out else np.empty((0, 2), dtype=np.int64)
    return np.unique(e.astype(np.int64), axis=0)


def pave_contractors(config: VgstvConfig, epsilon: float, *, mirror: bool | None = None,
                     max_boxes: int = 20_000_000, budget: PavingBudget | None = None) -> Paving:
    """Per-envelope pavings (Algorithm 3 with forward-backward contractors, :mod:`.contractors`)
    merged into one :class:`Paving`: the inner boxes of every envelope, plus the boundary boxes of
    the per-envelope pavings that the union test of Algorithm 2 proves (they straddle the frontier
    between envelopes, e.g. the flat posture q1 = 0 of Fig. 4.21 b, which no per-envelope inner set
    can reach: there the envelope's constraint is 0). ``possible`` comes from the union evaluator;
    edges from :func:`box_adjacency` (boxes are not dyadic cells; overlapping boxes are joined).
    ``mirror``: envelopes whose mirror image was paved are mirrored (symmetric angle domains).
    ``budget`` (default: ``max_boxes`` only) bounds the boxes processed over all envelopes and the time."""

    ia.assert_round_to_nearest()
    t0 = time.perf_counter()
    budget = budget or PavingBudget(max_boxes=max_boxes)
    budget.check_envelopes(envelope_count(config.n_wheels), config.n_wheels)
    clock = budget.start()
    model = compile_model(config.n_wheels)
    d, nh = config.dim, len(model.envelopes)
    limit = budget.box_limit(d, nh)
    root_lo, root_hi, periodic = config.lo, config.hi, config.periodic
    if mirror is None:
        mirror = bool(np.all(root_lo[0::2] == -root_hi[0::2]))
    perm = mirror_permutation(model)
    ang = np.zeros(d, dtype=bool)
    ang[0::2] = True
    res: dict[int, tuple] = {}
    processed = 0
    for h in range(nh):
        src = int(np.flatnonzero(perm == h)[0])  # the envelope h is the mirror image of
        if mirror and src in res:
            ilo, ihi, blo, bhi = res[src]
            f = lambda a, b: (np.where(ang, -b, a), np.where(ang, -a, b))  # noqa: E731
            res[h] = (*f(ilo, ihi), *f(blo, bhi))
            continue
        ilo, ihi, blo, bhi, n = pave_envelope_contractors(model, config.base_length, h, root_lo, root_hi,
                                                          config.track_min, config.track_max, epsilon,
                                                          clock=clock, limit=limit)
        processed += n
        res[h] = (ilo, ihi, blo, bhi)
    t_eval = time.perf_counter() - t0
    in_lo = np.concatenate([r[0] for r in res.values()])
    in_hi = np.concatenate([r[1] for r in res.values()])
    bd_lo = np.concatenate([r[2] for r in res.values()])
    bd_hi = np.concatenate([r[3] for r in res.values()])
    ev = Evaluator(model, config.base_length)
    poss_parts = []
    chunk = 1 << 13
    for s in range(0, in_lo.shape[0], chunk):
        e = ev.evaluate(in_lo[s:s + chunk], in_hi[s:s + chunk])
        poss_parts.append(~e.excluded)
    keep_bd = np.zeros(bd_lo.shape[0], dtype=bool)
    for s in range(0, bd_lo.shape[0], chunk):
        inner, _outer, poss = ev.classify(bd_lo[s:s + chunk], bd_hi[s:s + chunk], config.track_min,
                                          config.track_max)
        keep_bd[s:s + chunk] = inner & np.all(bd_hi[s:s + chunk] > bd_lo[s:s + chunk], axis=1)
        poss_parts.append(poss[keep_bd[s:s + chunk]])
    lo_all = np.concatenate([in_lo, bd_lo[keep_bd]])
    hi_all = np.concatenate([in_hi, bd_hi[keep_bd]])
    poss_all = np.concatenate(poss_parts) if poss_parts else np.empty((0, nh), dtype=bool)
    tc = time.perf_counter()
    edges = box_adjacency(lo_all, hi_all, root_lo, root_hi, periodic)
    t_graph = time.perf_counter() - tc
    bridges, t_bridges = _bridge(config, model, lo_all, hi_all, edges, clock)
    stats = {"evaluated": int(processed), "inner": int(lo_all.shape[0]), "boundary": int((~keep_bd).sum()),
             "promoted_boundary": int(keep_bd.sum()), "edges": int(edges.shape[0]),
             "seconds": time.perf_counter() - t0, "seconds_eval": t_eval, "seconds_graph": t_graph,
             "seconds_bridges": t_bridges, "bridges": int(bridges.pairs.shape[0]), "bridges_tried": bridges.tried,
             "method": "contractors", "contact": "face", "forbid_crossing": False, "mirror": bool(mirror)}
    return Paving(config, float(epsilon), "face", lo_all, hi_all, poss_all, edges, bd_lo[~keep_bd],
                  bd_hi[~keep_bd], model.names, stats, bridges.pairs, bridges.possible)


#: the modules whose code decides a paving's content (boxes, classification, bridges)
_PAVING_MODULES = ("boxes", "bridges", "budget", "certify", "contractors", "envelopes", "inclusion",
                   "inclusion_kernel", "interval", "model", "paving")


@functools.cache
def code_key() -> str:
    """12 hex digits of the SHA-256 of the paving modules' syntax trees (comments and layout left
    out): a cached paving is used only by the code that computed it (a change that moves one
    bridge changes the file name); computed at the cache's first use. Without the sources (a
    bytecode-only install): the format version."""
    h = hashlib.sha256()
    try:
        for name in _PAVING_MODULES:
            h.update(ast.dump(ast.parse(Path(__file__).with_name(f"{name}.py").read_text())).encode())
    except (OSError, SyntaxError, UnicodeDecodeError):
        return f"{PAVING_VERSION:012d}"
    return h.hexdigest()[:12]


def cache_dir() -> Path:
    """$B2P2_CACHE_DIR/planning, else $XDG_CACHE_HOME/b2p2/planning, else ~/.cache/b2p2/planning."""
    base = os.environ.get("B2P2_CACHE_DIR")
    if base:
        return Path(base) / "planning"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "b2p2" / "planning"


def cache_path(config: VgstvConfig, epsilon: float, contact: str, forbid_crossing: bool,
               directory: str | os.PathLike[str] | None = None, angle_extra_cuts: int = 0,
               method: str = "sivia") -> Path:
    """Cache file of a paving. The precision is written with repr (the shortest string that reads
    back to the same float), so two different epsilons never share a file."""
    d = Path(directory) if directory else cache_dir()
    tag = (f"{config.key()}-eps{float(epsilon)!r}-a{angle_extra_cuts:+d}-{contact}{'-nocross' if forbid_crossing else ''}"
           f"{'' if method == 'sivia' else '-' + method}-v{PAVING_VERSION}")
    return d / f"paving-{tag}-{code_key()}.npz.zst"


def _older_codes(path: Path) -> list[Path]:
    """Cache files of the same paving computed by other versions of the code (with another code
    key, or named without one)."""
    key = code_key()
    stem = path.name[:-len(f"-{key}.npz.zst")]
    keyed = path.parent.glob(f"{glob.escape(stem)}-{'[0-9a-f]' * len(key)}.npz.zst")
    return [p for p in keyed if p != path] + [p for p in [path.with_name(f"{stem}.npz.zst")] if p.exists()]


def cached_pave(config: VgstvConfig, epsilon: float, *, contact: str = "face", forbid_crossing: bool = False,
                directory: str | os.PathLike[str] | None = None, progress: bool | None = None,
                use_cache: bool = True, angle_extra_cuts: int = 0, workers: int = 1,
                max_boxes: int = 20_000_000, method: str = "sivia", max_seconds: float = math.inf,
                max_bytes: float = DEFAULT_MAX_BYTES, max_envelopes: int = DEFAULT_MAX_ENVELOPES,
                write: bool = True) -> Paving:
    """:func:`pave`, read from / written to the on-disk cache (zstd-compressed npz, keyed by config, precision and method;
    a file whose stored key or epsilon differs is ignored and recomputed). The budget applies to
    computing only: a cached paving is returned whatever its size. ``write=False``: a computed
    paving is not written; its ``stats["cache_path"]`` says where :func:`store_paving` would put it."""
    path = cache_path(config, epsilon, contact, forbid_crossing, directory, angle_extra_cuts, method)
    if use_cache and path.is_file():
        try:
            p = Paving.load(path, config, epsilon)
            p.stats["cached"] = True
            return p
        except (ValueError, KeyError, OSError):
            pass
    p = pave(config, epsilon, contact=contact, forbid_crossing=forbid_crossing, progress=progress,
             angle_extra_cuts=angle_extra_cuts, workers=workers, max_boxes=max_boxes, method=method,
             max_seconds=max_seconds, max_bytes=max_bytes, max_envelopes=max_envelopes)
    p.stats["cached"] = False
    if use_cache and write:
        store_paving(p, path)
    elif use_cache:
        p.stats["cache_path"] = str(path)
    return p


def store_paving(paving: Paving, path: str | os.PathLike[str]) -> None:
    """Write ``paving`` to its cache file atomically (a temporary file, then a rename); the files of
    the same paving left by other versions of the code go (up to 160 MB each)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.tmp{os.getpid()}")
    paving.save(tmp)
    os.replace(tmp, path)
    for old in _older_codes(path):
        old.unlink(missing_ok=True)
