#!/usr/bin/env python3
"""Benchmark of the constrained joint-space planner, against its targets. Prints figures.

2-stage robot of thesis §4.5: q = [-π, π] x [5, 20] x [-π, π] x [5, 20], L in [59, 62], and
B = 12.5 (the thesis does not give B; chosen so that H123 -> H1234 (Fig. 4.23) exists and the set is rich: see
b2p2_planning/doc/planner.md). All 14 envelopes (the thesis's 12 + H134, H143).

1. Paving (SIVIA over all envelopes, numpy, outward rounding) at the given resolution: time,
   boxes evaluated, inner boxes, size of the main component. Target: >= 200 000 boxes in the
   main component in <= 10 s.
2. The same envelope CSP (H1234: G_1234 >= 0, L_1234 in [59, 62], identical rotation-invariant
   formulas, variables scaled to [0, 1] so both bisect by relative width, same epsilon) solved
   by our per-envelope SIVIA and by codac 2.1.2's sivia in a SUBPROCESS (codac switches the
   rounding mode of its process). Ratio reported.
3. Graph building (face adjacency, CSR, components, clusters). Target <= 5 s.
4. Path queries between random points of the main component: p50 / p99. Target p50 <= 5 ms,
   p99 <= 50 ms.

Usage: ./b2p2 bench planning [--exp 6 --extra-cuts 0,1,0,0 --codac-exp 5 --queries 300 --workers 2]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

from b2p2_core.planning.envelopes import compile_model
from b2p2_core.planning.graph import BoxGraph
from b2p2_core.planning.model import VgstvConfig
from b2p2_core.planning.paving import face_adjacency, pave, pave_envelope
from b2p2_core.planning.planner import Planner, warm_up

B = 12.5
CFG = VgstvConfig(2, B, (-math.pi, 5.0, -math.pi, 5.0), (math.pi, 20.0, math.pi, 20.0), 59.0, 62.0,
                  name="thesis_2stage")


def codac_source(cfg: VgstvConfig, envelope: str, eps: float) -> str:
    """A codac script for the envelope CSP with the planner's own rotation-invariant terms."""
    m = compile_model(cfg.n_wheels, only=(envelope,))
    env = m.envelopes[0]
    lo, w = cfg.lo, cfg.hi - cfg.lo
    q = [f"({float(lo[j])!r} + {float(w[j])!r} * x[{j}])" for j in range(cfg.dim)]
    links = [repr(cfg.base_length)] + [q[2 * k - 1] for k in range(1, m.n_links)]

    def psi(a: int, b: int) -> str:
        return " + ".join(q[2 * j - 2] for j in range(a + 1, b + 1))

    def cross(terms) -> str:
        return " + ".join(f"({coef}) * {links[a]} * {links[b]} * sin({psi(a, b)})" for a, b, coef in terms) or "0"

    def dist(c) -> str:
        nz = [k for k, v in enumerate(c) if v]
        if len(nz) == 1:
            return links[nz[0]]
        parts = [f"sqr({links[k]})" for k in nz]
        for i, a in enumerate(nz):
            for b in nz[i + 1:]:
                parts.append(f"({2 * c[a] * c[b]}) * {links[a]} * {links[b]} * cos({psi(a, b)})")
        return f"sqrt({' + '.join(parts)})"

    exprs = [cross(m.cross[ci]) for ci in env.constraints]
    perim = " + ".join(dist(m.dists[di]) for di in env.edges)
    y = ", ".join(["[0, oo]"] * len(exprs) + [f"[{cfg.track_min!r}, {cfg.track_max!r}]"])
    return f"""
import time, json
from codac import *
x = VectorVar({cfg.dim})
f = AnalyticFunction([x], vec({', '.join(exprs)}, {perim}))
X0 = IntervalVector([[0, 1]] * {cfg.dim})
Y = IntervalVector([{y}])
t, c = time.perf_counter(), time.process_time()
p = sivia(X0, f, Y, {eps!r})
dt, dc = time.perf_counter() - t, time.process_time() - c
inner = leaves = 0
def visit(n):
    global inner, leaves
    if n.is_leaf():
        leaves += 1
        bo, bi = n.boxes()
        if bi.is_empty() and not bo.is_empty():  # (outer approx. of S, of its complement)
            inner += 1
    return True
p.tree().visit(visit)
print(json.dumps({{"seconds": dt, "cpu": dc, "inner": inner, "leaves": leaves}}))
"""


def run_codac(cfg: VgstvConfig, envelope: str, eps: float, timeout: float) -> dict:
    src = codac_source(cfg, envelope, eps)
    try:
        out = subprocess.run([sys.executable, "-c", src], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {timeout:.0f} s"}
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"rc {out.returncode}"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--exp", type=int, default=6, help="every joint cut to 2^-k of its range (default 6)")
    ap.add_argument("--extra-cuts", default="0,1,0,0",
                    help="extra cuts per joint q1..q4 (default 0,1,0,0: q2 to 2^-7)")
    ap.add_argument("--codac-exp", type=int, default=5, help="epsilon 2^-k of the codac comparison (default 5)")
    ap.add_argument("--codac-timeout", type=float, default=300.0)
    ap.add_argument("--no-codac", action="store_true")
    ap.add_argument("--queries", type=int, default=300)
    ap.add_argument("--workers", type=int, default=2, help="paving processes (default 2 = the cores here)")
    ap.add_argument("--max-boxes", type=int, default=200_000_000,
                    help="paving budget: boxes evaluated in total (default 2e8; the node's default is 2e7)")
    ap.add_argument("--save", default="", help="also write the paving to this file (zstd-compressed npz)")
    ap.add_argument("--contractors-exp", type=int, default=0,
                    help="also pave envelope H1234 at 2^-k with the forward-backward contractors (Algorithm 3)"
                         " and with the inclusion test (0 = off, the default; 5 takes ~2 s, 6 ~20 s)")
    ap.add_argument("--contractors-only", action="store_true", help="only the contractor comparison")
    args = ap.parse_args()
    if args.contractors_only:
        bench_contractors(args.contractors_exp or 5)
        return 0
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} (shared); B = {B}; "
          f"envelopes: {len(compile_model(4).envelopes)}")

    # the compiled loops, loaded from numba's disk cache (compiled on the first run after an install)
    t0 = time.perf_counter()
    warm_up()
    print(f"compiled loops loaded in {time.perf_counter() - t0:.2f} s (not in the figures below)")

    # 1. paving
    eps = 2.0 ** -args.exp
    extra = tuple(int(v) for v in args.extra_cuts.split(","))
    t0, c0, k0 = time.perf_counter(), time.process_time(), os.times()
    p = pave(CFG, eps, progress=False, extra_cuts=extra, workers=args.workers, max_boxes=args.max_boxes,
             max_bytes=float("inf"))
    k1 = os.times()
    t_pave = time.perf_counter() - t0
    c_pave = time.process_time() - c0 + (k1.children_user - k0.children_user) + (k1.children_system - k0.children_system)
    if args.save:
        p.save(args.save)
    st = p.stats
    # 3. graph: adjacency (already inside pave) + CSR/components/clusters
    t1, c1 = time.perf_counter(), time.process_time()
    g = BoxGraph(p)
    t_graph_obj, c_graph_obj = time.perf_counter() - t1, time.process_time() - c1
    c2 = time.process_time()
    from b2p2_core.planning.paving import grid_indices  # noqa: F401  (re-time the adjacency join alone)
    cuts = np.rint(np.log2((CFG.hi - CFG.lo) / (p.hi - p.lo))).astype(np.int16)
    face_adjacency(p.lo, cuts, CFG.lo, CFG.hi, CFG.periodic)
    c_adj = time.process_time() - c2
    main_comp = int(g.component_sizes.max()) if g.n else 0
    print(f"paving: joints cut to 2^-{args.exp} of their ranges, + {extra} extra cuts, "
          f"{args.workers} process(es), mirror symmetry {p.stats['mirror']}")
    print(f"  evaluated {st['evaluated']:,} boxes, inner {p.size:,}, boundary {st['boundary']:,}, "
          f"{st['generations']} generations")
    print(f"  time {t_pave:.2f} s wall, {c_pave:.2f} s CPU of all processes "
          f"(evaluation {st['seconds_eval']:.2f} s, adjacency {st['seconds_graph']:.2f} s)"
          f"  [target <= 10 s]")
    print(f"  main component {main_comp:,} boxes of {g.n_components:,} components  [target >= 200 000]")
    print(f"graph: {st['edges']:,} edges; adjacency {st['seconds_graph']:.2f} s + CSR/components/clusters "
          f"{t_graph_obj:.2f} s = {st['seconds_graph'] + t_graph_obj:.2f} s wall; CPU {c_adj:.2f} + "
          f"{c_graph_obj:.2f} = {c_adj + c_graph_obj:.2f} s  [target <= 5 s]")

    # 4. path queries
    planner = Planner(p)
    rng = np.random.default_rng(0)
    pool = np.flatnonzero(g.component == int(np.argmax(g.component_sizes)))
    for alg in ("astar", "dijkstra"):
        times, cpu, lens = [], [], []
        n = args.queries if alg == "astar" else max(20, args.queries // 10)
        for _ in range(n):
            b = rng.choice(pool, 2)
            s, e = rng.uniform(g.lo[b[0]], g.hi[b[0]]), rng.uniform(g.lo[b[1]], g.hi[b[1]])
            t, c = time.perf_counter(), time.process_time()
            r = planner.plan(s, e, alg)
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
            assert r.ok, r.message
            lens.append(len(r.boxes))
        tm, tc = np.array(times) * 1e3, np.array(cpu) * 1e3
        print(f"path queries ({alg}, {n} random pairs in the main component, mean {np.mean(lens):.0f} boxes): "
              f"wall p50 {np.percentile(tm, 50):.2f} ms, p99 {np.percentile(tm, 99):.2f} ms; "
              f"CPU p50 {np.percentile(tc, 50):.2f} ms, p99 {np.percentile(tc, 99):.2f} ms"
              + ("  [target p50 <= 5 ms, p99 <= 50 ms]" if alg == "astar" else ""))
    times = []
    for _ in range(30):
        b = rng.choice(pool, 2)
        s, e = rng.uniform(g.lo[b[0]], g.hi[b[0]]), rng.uniform(g.lo[b[1]], g.hi[b[1]])
        t = time.perf_counter()
        r = planner.plan(s, e, "astar", smooth=True)
        times.append(time.perf_counter() - t)
    print(f"path queries with certified smoothing: p50 {np.percentile(times, 50) * 1e3:.1f} ms")

    # 2. codac on the identical envelope CSP
    ceps = 2.0 ** -args.codac_exp
    t, c0 = time.perf_counter(), time.process_time()
    lo, hi, nb, ne = pave_envelope(CFG, "H1234", ceps)
    ours, ours_cpu = time.perf_counter() - t, time.process_time() - c0
    print(f"envelope CSP H1234, epsilon 2^-{args.codac_exp}: numpy {ours:.2f} s wall, {ours_cpu:.2f} s CPU "
          f"({lo.shape[0]:,} inner, {ne:,} boxes evaluated, {nb:,} boundary)")
    if not args.no_codac:
        c = run_codac(CFG, "H1234", ceps, args.codac_timeout)
        if "error" in c:
            print(f"  codac: {c['error']}")
        else:
            print(f"  codac 2.1.2 sivia (subprocess): {c['seconds']:.2f} s wall, {c['cpu']:.2f} s CPU"
                  + f" ({c['inner']:,} inner of {c['leaves']:,} leaves; codac cuts at 0.49 of the width, so it"
                  + " goes one level deeper at the same epsilon)")
            per_codac = c["cpu"] / max(2 * c["leaves"] - 1, 1)
            per_ours = ours_cpu / max(ne, 1)
            print(f"  ratio codac / numpy: wall {c['seconds'] / ours:.0f}x, CPU {c['cpu'] / max(ours_cpu, 1e-9):.0f}x, "
                  f"CPU per evaluated box {per_codac / per_ours:.0f}x "
                  f"({per_codac * 1e6:.1f} vs {per_ours * 1e6:.2f} us)")
    if args.contractors_exp:
        bench_contractors(args.contractors_exp)
    return 0


def bench_contractors(k: int) -> None:
    """Envelope H1234 of the 2-stage robot at epsilon 2^-k: Algorithm 3 with the forward-backward
    contractors vs the inclusion test as degenerate contractor (same CSP, same epsilon). Volumes are
    relative to the domain; the boundary volume bounds how much of the outer approximation is
    undecided."""
    from b2p2_core.planning.contractors import pave_envelope_contractors

    eps = 2.0 ** -k
    w = CFG.hi - CFG.lo
    model = compile_model(4)
    for method in ("inclusion", "contractors"):
        t, c0 = time.perf_counter(), time.process_time()
        if method == "inclusion":
            lo, hi, nb, ne = pave_envelope(CFG, "H1234", eps, method=method)
            bvol = nb * eps ** CFG.dim  # dyadic cells cut k times in every dimension
        else:
            lo, hi, blo, bhi, ne = pave_envelope_contractors(model, CFG.base_length, model.index("H1234"), CFG.lo,
                                                             CFG.hi, CFG.track_min, CFG.track_max, eps)
            nb = blo.shape[0]
            bvol = float(np.sum(np.prod((bhi - blo) / w, axis=1)))
        dt, dc = time.perf_counter() - t, time.process_time() - c0
        vol = float(np.sum(np.prod((hi - lo) / w, axis=1)))
        print(f"envelope CSP H1234, epsilon 2^-{k}, {method:>11}: {dt:.2f} s wall, {dc:.2f} s CPU, "
              f"{lo.shape[0]:,} inner boxes (volume {vol:.2e}), {nb:,} boundary (volume {bvol:.2e}), "
              f"{ne:,} boxes processed ({dc / max(ne, 1) * 1e6:.1f} us CPU each)")

if __name__ == "__main__":
    sys.exit(main())
