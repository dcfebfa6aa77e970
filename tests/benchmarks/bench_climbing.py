"""Stair-climbing benchmark: training speed, grid and random-stair success, GA vs CMA-ES.

    ./b2p2 bench climbing                       # 5 seeds, GA and CMA-ES (long: ~10 trainings)
    ./b2p2 bench climbing --seeds 1 --methods ga
    ./b2p2 bench climbing --speed-only          # training speed only: 40x100 GA and CMA-ES (~1-2 min)

Figures printed (and their targets):
- wall time of 40 generations x 100 individuals on the default training stairs (the thesis training
  stair and the 0.25 m curb; target <= 120 s),
  its CPU time (training process + evaluation workers, and the OS's count of reaped child
  processes), the number of processes (``--workers``, default: idle usable cores, 1 to 2), the
  machine load; and the speed-up against an in-process (workers=1) run of the first
  ``--baseline-generations`` generations measured in the same run (same seed: the bench also
  checks that those generations are bit-identical);
- per training seed: success on the thesis grid of Fig. 5.21 (physical reading, target 16/16),
  on >= 200 unseen random stairs (rise 0.10-0.22, run 0.22-0.32, 5-12 steps, jitter, sensor
  noise; target >= 90 % median over 5 seeds), tip-overs (target 0);
- GA vs CMA-ES: evaluations to reach the GA's final best fitness, wall time, success rates, and
  the success of the best-so-far individual against evaluations on the hard set (a table, and a
  plot with ``--plot``);
- the hard set (``--hard`` stairs of ``stairsets.hard_stairs``: high, steep, irregular), on the
  nominal model and on a slippery one (``--slippery-deg`` steepest haul angle): the hand policy,
  the shipped weights and every trained network, and the room any controller has there (the
  share of the hard stairs that at least one of the bench's controllers climbs);
- the hand-written policy and the shipped weights artifact on the same sets, for reference;
- with ``--graph N``: the grid and N random stairs of the grid's domain through whole node graphs
  (the acceptance evaluation, ``evaluate_climber --simulator graph``) for the shipped weights and
  every network trained in the run, with the wall time of each.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import time

import numpy as np
from burn import Burners

from b2p2_core.climbing.artifact import default_weights_path, load_weights
from b2p2_core.climbing.evaluation import evaluate
from b2p2_core.climbing.model import Calibration, PlanarRobot
from b2p2_core.climbing.network import NetworkPolicy, hand_policy
from b2p2_core.climbing.simulator import simulate
from b2p2_core.climbing.stairsets import StairBatch, hard_stairs, random_stairs, thesis_grid
from b2p2_core.climbing.training import (
    DEFAULT_TRAINING_STAIRS,
    Evaluator,
    default_validation_stairs,
    default_workers,
    train,
)
from b2p2_core.stairs import NAMED_STAIRS


def score(policy, grid, rnd, noise_seed):
    g = evaluate(policy, grid, noise_seed=noise_seed)
    r = evaluate(policy, rnd, noise_seed=noise_seed + 1)
    real = evaluate(policy, [NAMED_STAIRS["thesis_real"], NAMED_STAIRS["thesis_training"]], noise_seed=noise_seed + 2)
    top = [max(st.rise for st in s.steps) for s in rnd]
    climbed = [t for t, ok in zip(top, r.result.success) if ok]
    tipped = [t for t, ok in zip(top, r.result.tipped) if ok]
    return {"grid": int(g.result.success.sum()), "grid_tips": g.tipovers,
            "random": float(r.success_rate), "random_tips": r.tipovers,
            "real_training": [bool(v) for v in real.result.success],
            "highest_riser_climbed": max(climbed, default=0.0),
            "lowest_top_riser_tipped": min(tipped, default=float("inf"))}


#: generations (0-based) after which the best-so-far individual is scored on the hard set
CHECKPOINTS = (0, 4, 9, 19, 29, 39)


def hard_success(weights: np.ndarray, hard, model: PlanarRobot | None = None, noise_seed: int = 11) -> np.ndarray:
    """(N, S) climbed flags of the networks ``weights`` (N, 15) on the hard stairs (one batch)."""
    w = np.atleast_2d(weights)
    rows = [st for st in hard for _ in range(len(w))]
    res = simulate(NetworkPolicy(np.tile(w, (len(hard), 1))), StairBatch.from_stairs(rows), model,
                   noise_seeds=noise_seed)
    return res.success.reshape(len(hard), len(w)).T


def hand_hard(hard, model: PlanarRobot | None = None, noise_seed: int = 11) -> np.ndarray:
    """(S,) climbed flags of the hand policy on the hard stairs."""
    return simulate(hand_policy, StairBatch.from_stairs(hard), model, noise_seeds=noise_seed).success


def ceiling(rnd, highest: float) -> float:
    """Share of the random stairs whose every riser is <= ``highest`` (m): the success any
    controller can reach if the model's riser limit is ``highest``."""
    return float(np.mean([max(st.rise for st in s.steps) <= highest for s in rnd]))


def timed_train(meth: str, ev: Evaluator, seed: int, args, generations: int | None = None, workers: int | None = -1):
    """train() with the figures of the speed target: (TrainResult, {children_cpu_s, load (before, after)})."""
    w = args.workers if workers == -1 else workers
    load0 = os.getloadavg()[0]
    ch0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = train(meth, ev, seed, args.generations if generations is None else generations, args.population, workers=w)
    ch1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r, {"children_cpu_s": (ch1.ru_utime + ch1.ru_stime) - (ch0.ru_utime + ch0.ru_stime),
               "load": (load0, os.getloadavg()[0])}


def speedup_line(meth: str, r, args) -> dict | None:
    """In-process baseline of the first generations (seed 0) against the run ``r``: speed-up and identity."""
    g = min(args.baseline_generations, args.generations)
    if g <= 0:
        return None
    if r.workers == 1:
        print(f"  {meth:>5} speed-up: x1.00, this run was in-process (workers=1: no idle core at its start, "
              f"load {os.getloadavg()[0]:.1f}; --workers 2 forces two processes)", flush=True)
        return {"generations": g, "ratio": 1.0, "identical": True, "inprocess": True}
    evaluator = Evaluator(fresh_random=args.fresh_random, validation=default_validation_stairs(args.validation))
    b, t = timed_train(meth, evaluator, 0, args, generations=g, workers=1)
    same = [h[:6] for h in b.history.rows] == [h[:6] for h in r.history.rows[:g]]
    par = r.history.rows[g - 1][6]  # wall s of the parallel run after g generations
    ratio = b.wall_time / par if par > 0 else float("nan")
    print(f"  {meth:>5} speed-up: first {g} generations in {par:.1f} s with {r.workers} processes vs {b.wall_time:.1f} s "
          f"in-process (workers=1, {b.cpu_time:.1f} s CPU, load {t['load'][0]:.1f}->{t['load'][1]:.1f}): "
          f"x{ratio:.2f}; in-process 40-generation estimate {b.wall_time * args.generations / g:.0f} s; "
          f"results identical: {same}", flush=True)
    return {"generations": g, "parallel_s": par, "inprocess_s": b.wall_time, "ratio": ratio, "identical": same}


def speed(args) -> int:
    """--speed-only: 40 x 100 on the default training stairs, seed 0, each method, with the in-process baseline."""
    print(f"training speed: {args.generations} generations x {args.population} individuals, training stairs "
          + "+".join(DEFAULT_TRAINING_STAIRS) + ", "
          f"seed 0, workers {args.workers if args.workers is not None else default_workers()} "
          f"(cores usable {len(os.sched_getaffinity(0))}), load {os.getloadavg()[0]:.2f}", flush=True)
    out = {}
    for meth in [m for m in args.methods.split(",") if m]:
        evaluator = Evaluator(fresh_random=args.fresh_random, validation=default_validation_stairs(args.validation))
        r, t = timed_train(meth, evaluator, 0, args)
        print(f"{meth:>5}: {args.generations}x{args.population} in {r.wall_time:.1f} s wall (target <= 120 s), "
              f"{r.cpu_time:.1f} s CPU over {r.workers} process(es) (reaped children: {t['children_cpu_s']:.1f} s), "
              f"load {t['load'][0]:.2f}->{t['load'][1]:.2f}, best f {r.best_fitness:.2f}", flush=True)
        out[meth] = {"wall_s": r.wall_time, "cpu_s": r.cpu_time, "workers": r.workers, "best_fitness": r.best_fitness,
                     "children_cpu_s": t["children_cpu_s"], "load": t["load"], "speedup": speedup_line(meth, r, args)}
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"speed": out}, fh, indent=1)
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--methods", default="ga,cmaes")
    ap.add_argument("--generations", type=int, default=40)
    ap.add_argument("--population", type=int, default=100)
    ap.add_argument("--random", type=int, default=200)
    ap.add_argument("--json", default=None)
    ap.add_argument("--validation", type=int, default=12,
                    help="final model selection on 2 N validation stairs: N of the random-stair distribution and N of the "
                         "grid's domain (training.default_validation_stairs; 0: the thesis's best training fitness)")
    ap.add_argument("--fresh-random", type=int, default=0,
                    help="train on the training stair plus N fresh random stairs per generation (disjoint seeds)")
    ap.add_argument("--workers", type=int, default=None,
                    help="evaluation processes per training (default: idle usable cores, 1 to 2; 1 = in-process)")
    ap.add_argument("--baseline-generations", type=int, default=5,
                    help="in-process (workers=1) baseline of the first N generations, seed 0, for the speed-up (0: none)")
    ap.add_argument("--speed-only", action="store_true",
                    help="only the training speed figures (one seed, no scoring on the grid / random stairs)")
    ap.add_argument("--burn", type=int, default=0, metavar="K", help="background processes each spinning a core")
    ap.add_argument("--hard", type=int, default=60, help="stairs of the hard set (stairsets.hard_stairs)")
    ap.add_argument("--slippery-deg", type=float, default=60.0,
                    help="steepest haul angle of the slippery model the hard set is also run on (deg; nominal 68)")
    ap.add_argument("--plot", default=None, help="PNG: success on the hard set against evaluations, GA and CMA-ES")
    ap.add_argument("--graph", type=int, default=0, metavar="N",
                    help="also run the grid and N random stairs of the grid's domain through the node graph "
                         "(evaluate_climber --simulator graph) for the shipped weights and each trained network")
    ap.add_argument("--graph-jobs", type=int, default=2, help="systems side by side for --graph (default 2)")
    args = ap.parse_args()
    if args.burn < 0:
        ap.error("--burn must be >= 0")
    try:
        with Burners(args.burn) as burn:
            code = speed(args) if args.speed_only else full(args)
    except KeyboardInterrupt:  # the burners and any running node graphs are stopped on the way out
        print("bench climbing: interrupted", flush=True)
        return 130
    print(f"load during the bench: {burn.report().summary()}")
    return code


def full(args: argparse.Namespace) -> int:
    """The whole bench: the hand policy and the shipped weights, then every seed of every method."""
    grid = thesis_grid()
    # unseen: training uses the thesis training stair and curb_025 (+ --fresh-random stairs of seeds 9e6+)
    rnd = random_stairs(args.random, seed=424242)
    out: dict = {"runs": []}
    print(f"grid: {len(grid)} stairs (runs 15-30 cm x rises 10-25 cm); random: {len(rnd)} stairs")
    t0 = time.perf_counter()
    hp = score(hand_policy, grid, rnd, 7)
    print(f"hand-written policy: grid {hp['grid']}/16 (tips {hp['grid_tips']}), random {100 * hp['random']:.1f} % "
          f"(tips {hp['random_tips']}), thesis real/training {hp['real_training']}  [{time.perf_counter() - t0:.1f} s]")
    out["hand"] = hp
    hi = hp["highest_riser_climbed"]
    print(f"model riser limit: highest riser of a climbed random stair {hi:.4f} m, lowest top riser of a tipped one "
          f"{hp['lowest_top_riser_tipped']:.4f} m; random stairs with every riser <= {hi:.4f} m: "
          f"{100 * ceiling(rnd, hi):.1f} % (the ceiling for any controller with this limit)")
    try:
        w, spec, doc = load_weights(default_weights_path())
        sp = score(NetworkPolicy(w[None, :], spec), grid, rnd, 7)
        print(f"shipped artifact {doc.get('version')}: grid {sp['grid']}/16 (tips {sp['grid_tips']}), random "
              f"{100 * sp['random']:.1f} % (tips {sp['random_tips']}), thesis real/training {sp['real_training']}")
        out["shipped"] = sp
    except (OSError, ValueError) as exc:
        print(f"shipped artifact: {exc}")
        w = None
    hard = hard_stairs(args.hard, seed=515)
    slip = PlanarRobot.from_robot(calibration=Calibration(max_climb_angle=float(np.radians(args.slippery_deg))))
    hh, hs = hand_hard(hard), hand_hard(hard, slip)
    room = {"nominal": hh.copy(), "slippery": hs.copy()}
    out["hard"] = {"stairs": len(hard), "slippery_deg": args.slippery_deg,
                   "hand": float(hh.mean()), "hand_slippery": float(hs.mean())}
    line = (f"hard set: {len(hard)} stairs (high / steep / irregular thirds); hand policy {100 * hh.mean():.1f} % "
            f"(slippery, {args.slippery_deg:g} deg haul: {100 * hs.mean():.1f} %)")
    if w is not None:
        sh, ss = hard_success(w, hard)[0], hard_success(w, hard, slip)[0]
        room["nominal"] |= sh
        room["slippery"] |= ss
        out["hard"].update(shipped=float(sh.mean()), shipped_slippery=float(ss.mean()))
        line += f"; shipped weights {100 * sh.mean():.1f} % (slippery {100 * ss.mean():.1f} %)"
    print(line, flush=True)
    methods = [m for m in args.methods.split(",") if m]
    for seed in range(args.seeds):
        ga_final = None
        for meth in methods:
            ev = Evaluator(fresh_random=args.fresh_random, validation=default_validation_stairs(args.validation))
            r, t = timed_train(meth, ev, seed, args)
            if seed == 0:
                speedup_line(meth, r, args)
            s = score(NetworkPolicy(r.weights[None, :]), grid, rnd, 1000 + seed)
            row = {"method": meth, "seed": seed, "wall_s": r.wall_time, "evaluations": r.evaluations,
                   "best_fitness": r.best_fitness, "fresh_random": args.fresh_random, **s, "history": r.history.rows,
                   "weights": [float(v) for v in r.weights], "cpu_s": r.cpu_time, "workers": r.workers,
                   "children_cpu_s": t["children_cpu_s"], "load": t["load"]}
            gens = sorted({g for g in CHECKPOINTS if g < len(r.history.best_weights)} | {len(r.history.best_weights) - 1})
            curve = hard_success(np.array([r.history.best_weights[g] for g in gens]), hard)
            final, final_s = hard_success(r.weights, hard)[0], hard_success(r.weights, hard, slip)[0]
            room["nominal"] |= curve.any(0) | final
            room["slippery"] |= final_s
            row.update(hard=float(final.mean()), hard_slippery=float(final_s.mean()),
                       hard_curve=[(r.history.rows[g][5], float(c.mean())) for g, c in zip(gens, curve)])
            if meth == "ga":
                ga_final = r.best_fitness
            out["runs"].append(row)
            if args.json:
                with open(args.json, "w", encoding="utf-8") as fh:
                    json.dump(out, fh, indent=1)
            print(f"seed {seed} {meth:>5}: {args.generations}x{args.population} in {r.wall_time:6.1f} s wall "
                  f"({r.cpu_time:.1f} s CPU over {r.workers} process(es), load {t['load'][0]:.1f}->{t['load'][1]:.1f}), "
                  f"best f {r.best_fitness:7.2f} (returned {r.fitness:7.2f}, "
                  f"validation {100 * (r.validation_success or 0):.0f} %), grid {s['grid']:2d}/16 (tips {s['grid_tips']}), "
                  f"random {100 * s['random']:5.1f} % (tips {s['random_tips']}), real/training {s['real_training']}, "
                  f"hard {100 * row['hard']:.1f} % (slippery {100 * row['hard_slippery']:.1f} %); best so far on the "
                  "hard set after " + ", ".join(f"{e} evaluations {100 * v:.0f} %" for e, v in row["hard_curve"]),
                  flush=True)
        if ga_final is not None:
            for row in out["runs"]:
                if row["seed"] == seed:
                    e = next((h[5] for h in row["history"] if h[3] >= ga_final), None)
                    row["evals_to_ga_final"] = e
                    print(f"seed {seed} {row['method']:>5}: evaluations to reach the GA's final best "
                          f"{ga_final:.2f}: {e if e is not None else 'not reached'}")
    for meth in methods:
        rows = [r for r in out["runs"] if r["method"] == meth]
        if not rows:
            continue
        print(f"\n{meth}: median over {len(rows)} seeds: wall {statistics.median(r['wall_s'] for r in rows):.1f} s, "
              f"grid {statistics.median(r['grid'] for r in rows)}/16, "
              f"random {100 * statistics.median(r['random'] for r in rows):.1f} %, "
              f"tip-overs (sum) {sum(r['grid_tips'] + r['random_tips'] for r in rows)}, "
              f"CPU {statistics.median(r['cpu_s'] for r in rows):.1f} s, "
              f"reached the GA's final best in {sum(r.get('evals_to_ga_final') is not None for r in rows)}/{len(rows)} "
              f"seeds, evaluations {[r.get('evals_to_ga_final') for r in rows]}")
        if args.json:
            with open(args.json, "w", encoding="utf-8") as fh:
                json.dump(out, fh, indent=1)
    hard_summary(args, out, methods, room)
    if args.graph:
        graph_figures(args, out)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)
    return 0


def hard_summary(args: argparse.Namespace, out: dict, methods: list[str], room: dict) -> None:
    """The hard set: success against evaluations per method (median and range over the seeds),
    the room any controller has there, and the plot (``--plot``)."""
    h = out["hard"]
    print(f"\nhard set, success of the best-so-far individual against evaluations (median [min-max] over seeds; "
          f"hand policy {100 * h['hand']:.1f} %, shipped weights {100 * h.get('shipped', float('nan')):.1f} %):")
    curves = {}
    for meth in methods:
        rows = [r for r in out["runs"] if r["method"] == meth and r.get("hard_curve")]
        if not rows:
            continue
        evals = [e for e, _ in rows[0]["hard_curve"]]
        vals = np.array([[v for _, v in r["hard_curve"]] for r in rows])  # (seeds, checkpoints)
        curves[meth] = (evals, vals)
        print(f"  {meth:>5}: " + ", ".join(f"{e}: {100 * np.median(v):.0f} [{100 * v.min():.0f}-{100 * v.max():.0f}] %"
                                          for e, v in zip(evals, vals.T))
              + f"; final selection {100 * statistics.median(r['hard'] for r in rows):.1f} % "
                f"(slippery {100 * statistics.median(r['hard_slippery'] for r in rows):.1f} %)")
    h.update(room=float(room["nominal"].mean()), room_slippery=float(room["slippery"].mean()))
    print(f"  room: {100 * room['nominal'].mean():.1f} % of the hard stairs are climbed by at least one controller of "
          f"this bench (slippery: {100 * room['slippery'].mean():.1f} %), against the hand policy's "
          f"{100 * h['hand']:.1f} % ({100 * h['hand_slippery']:.1f} %): the most any controller gained here")
    if args.plot and curves:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4.2))
        for meth, (evals, vals) in curves.items():
            ax.plot(evals, 100 * np.median(vals, 0), marker="o", label=f"{meth} (median of {len(vals)} seeds)")
            ax.fill_between(evals, 100 * vals.min(0), 100 * vals.max(0), alpha=0.2)
        ax.axhline(100 * h["hand"], color="k", ls="--", lw=1, label="hand-written policy")
        if "shipped" in h:
            ax.axhline(100 * h["shipped"], color="g", ls=":", lw=1, label="shipped weights")
        ax.axhline(100 * h["room"], color="r", ls="-.", lw=1, label="climbed by any controller of the bench")
        ax.set_xlabel("evaluations (individuals simulated)")
        ax.set_ylabel(f"success on the hard set (%, {h['stairs']} stairs)")
        ax.set_title("best-so-far individual, quasi-static simulator")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"  plot: {args.plot}")


def graph_figures(args: argparse.Namespace, out: dict) -> None:
    """--graph N: the grid and N domain stairs through whole node graphs, for the shipped weights
    and every trained network (its weights written to an artifact the stair_climber loads)."""
    import tempfile
    from pathlib import Path

    from ament_index_python.packages import get_package_prefix

    from b2p2_control.graph_evaluation import evaluate_graph, summary
    from b2p2_core.climbing.artifact import save_weights
    from b2p2_core.climbing.network import NetworkSpec
    from b2p2_core.climbing.stairsets import domain_stairs

    bringup = [str(Path(get_package_prefix("b2p2_control")) / "lib" / "b2p2_control" / "bringup")]
    stairs = thesis_grid() + domain_stairs(args.graph, seed=1)
    root = Path(tempfile.mkdtemp(prefix="b2p2_bench_graph_"))
    first = int(os.environ.get("ROS_DOMAIN_ID", "59")) + 1
    candidates = [("shipped", None)] + [(f"{r['method']} seed {r['seed']}", r["weights"]) for r in out["runs"]]
    print(f"\nthrough the node graph: grid + {args.graph} domain stairs per network, {args.graph_jobs} jobs, "
          f"runs in {root}", flush=True)
    for label, weights in candidates:
        climber = {}
        if weights is not None:
            path = save_weights(root / f"{label.replace(' ', '_')}.yaml", np.asarray(weights), NetworkSpec(), label,
                                "bench", {"bench": "bench_climbing --graph"})
            climber = {"weights_file": str(path)}
        t0 = time.perf_counter()
        runs = evaluate_graph(bringup, stairs, root / label.replace(" ", "_"), jobs=args.graph_jobs,
                              first_domain=first, climber=climber)
        grid = sum(r.success for r in runs[:16])
        dom = [r for r in runs[16:]]
        print(f"graph {label:>14}: grid {grid}/16, domain {sum(r.success for r in dom)}/{len(dom)}; "
              + summary(runs, time.perf_counter() - t0), flush=True)
        out.setdefault("graph", []).append({"network": label, "grid": grid, "domain": sum(r.success for r in dom),
                                            "domain_n": len(dom), "tipped": sum(r.tipped for r in runs),
                                            "wall_s": time.perf_counter() - t0})


if __name__ == "__main__":
    raise SystemExit(main())
