"""Train the thesis stair-climbing network (GA of Algorithms 7-8 or CMA-ES) in the quasi-static simulator.

    ./b2p2 run b2p2_control train_climber --method ga --generations 40 --seed 0 \
        --out b2p2_control/config/climber_weights.yaml --plot /tmp/learning.png
    ./b2p2 run b2p2_control train_climber --compare --generations 40 --seed 0 --plot /tmp/compare.png
    ./b2p2 run b2p2_control train_climber --descend --compare --out b2p2_control/config/descent_weights.yaml

--descend trains the descent network (network.DESCENT_NETWORK: the hand descent posture plus a
learnt correction on the signed inclination and the distance) going down the training and
validation stairs from their top landings, at the descent speed (training.DESCENT_SIM).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from collections.abc import Sequence

from tqdm import tqdm

from b2p2_control.node_runtime import without_ros_args
from b2p2_core.climbing.artifact import save_weights
from b2p2_core.climbing.network import DESCENT_NETWORK
from b2p2_core.climbing.plots import learning_curves
from b2p2_core.climbing.training import (
    DEFAULT_DESCENT_TRAINING_STAIRS,
    DEFAULT_TRAINING_STAIRS,
    DESCENT_SIM,
    Evaluator,
    default_validation_stairs,
    train,
)
from b2p2_core.stairs import parse_stair_spec


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="train_climber", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--method", choices=("ga", "cmaes"), default="ga", help="optimiser (default: the thesis GA)")
    p.add_argument("--compare", action="store_true", help="run GA and CMA-ES side by side and print the comparison")
    p.add_argument("--generations", type=int, default=40)
    p.add_argument("--population", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--stair", action="append", default=None,
                   help="training stair(s): name, YAML file or NxRISExRUN (default: thesis_training and "
                        "curb_025, the grid's 0.25 m rise; --stair thesis_training alone is the thesis's set; "
                        "with --descend, also 6x0.23x0.17, a steep flight)")
    p.add_argument("--fresh-random", type=int, default=0,
                   help="deviation: add N fresh random stairs per generation to the training set (default 0)")
    p.add_argument("--validation", type=int, default=12,
                   help="deviation: return, among every generation's best, the one that climbs most of 2 N validation "
                        "random stairs, N of the benchmark's distribution (seed 31337) and N of the grid's domain "
                        "(rise 0.10-0.25 m, run 0.15-0.30 m, seed 31338), disjoint from the evaluation sets; "
                        "default 12; 0 = the thesis's best training fitness")
    p.add_argument("--descend", action="store_true",
                   help="train the descent network: down every stair from its top landing (default: climb)")
    p.add_argument("--out", default=None, help="write the best weights artifact (YAML) here")
    p.add_argument("--plot", default=None, help="write the learning curve (PNG) here (cf. Fig. 5.19)")
    p.add_argument("--json", default=None, help="write the history as JSON here")
    p.add_argument("--no-progress", action="store_true", help="no tqdm progress bar")
    p.add_argument("--workers", type=int, default=None,
                   help="processes evaluating each generation (default: the idle usable cores, i.e. cores minus "
                        "the load average, 1 to 2; 1 = in-process); the result does not depend on it")
    return p


def _evaluator(args: argparse.Namespace, stairs: list, validation: tuple) -> Evaluator:
    """The training's evaluator: climbing, or (``--descend``) the descent network going down."""
    if args.descend:
        return Evaluator(stairs=tuple(stairs), fresh_random=args.fresh_random, validation=validation, descend=True,
                         net=DESCENT_NETWORK, cfg=DESCENT_SIM)
    return Evaluator(stairs=tuple(stairs), fresh_random=args.fresh_random, validation=validation)


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    raw = list(sys.argv[1:] if argv is None else argv)
    raw = without_ros_args(["train_climber", *raw])
    args = build_parser().parse_args(raw)
    if args.workers is not None and args.workers < 1:
        build_parser().error("--workers must be >= 1")

    defaults = DEFAULT_DESCENT_TRAINING_STAIRS if args.descend else DEFAULT_TRAINING_STAIRS
    stairs = [parse_stair_spec(s) for s in (args.stair or defaults)]
    methods = ["ga", "cmaes"] if args.compare else [args.method]
    results = {}
    validation = default_validation_stairs(args.validation)
    # SIGTERM as Ctrl-C: the evaluation workers are stopped on the way out (no orphans)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        for meth in methods:
            ev = _evaluator(args, stairs, validation)
            # the evaluation workers start before the progress bar (and its monitor thread);
            # they are stopped on leaving the block, at once on Ctrl-C or an error
            with ev.parallel(args.workers, rows=args.population * len(stairs)):
                bar = tqdm(total=args.generations, desc=meth, disable=args.no_progress, unit="gen")

                def cb(gen, hist, bar=bar):
                    r = hist.rows[-1]
                    bar.set_postfix(mean=f"{r[1]:.1f}", best=f"{r[3]:.1f}", success=f"{r[4]:.2f}")
                    bar.update(1)

                try:
                    results[meth] = train(meth, ev, args.seed, args.generations, args.population, callback=cb,
                                          workers=args.workers)
                finally:
                    bar.close()
    except KeyboardInterrupt:
        print("train_climber: interrupted, evaluation workers stopped", file=sys.stderr)
        return 130

    for meth, r in results.items():
        val = (f"; returned: fitness {r.fitness:.2f}, chosen among {r.validation_candidates} generation bests by "
               f"validation ({100 * r.validation_success:.0f} % of {len(validation)} stairs)"
               if r.validation_success is not None else "")
        print(f"{meth}: best fitness {r.best_fitness:.2f}, {r.evaluations} evaluations, {r.wall_time:.1f} s wall, "
              f"{r.cpu_time:.1f} s CPU, {r.workers} process(es){val}")
    if args.compare:
        target = results["ga"].best_fitness
        for meth, r in results.items():
            e = r.history.evals_to_reach(target)
            reached = e if e is not None else "not reached"
            print(f"{meth}: evaluations to reach the GA's final best fitness {target:.2f}: {reached}")
    if args.plot:
        learning_curves({m: r.history.curve() for m, r in results.items()}, args.plot)
        print(f"learning curve: {args.plot}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({m: {"rows": r.history.rows, "best_fitness": r.best_fitness, "weights": list(map(float, r.weights)),
                           "wall_time": r.wall_time, "cpu_time": r.cpu_time, "workers": r.workers}
                       for m, r in results.items()}, fh, indent=1)
    if args.out:
        best = max(results.values(), key=lambda r: r.best_fitness) if args.compare else results[args.method]
        ev = _evaluator(args, stairs, validation)
        role = "descender" if args.descend else "climber"
        p = save_weights(args.out, best.weights, ev.net, name=f"{role}_{best.method}_seed{best.seed}",
                         version=f"{best.method}-s{best.seed}-g{args.generations}",
                         provenance={"method": best.method, "seed": best.seed, "generations": args.generations,
                                     "population": args.population, "best_fitness": best.best_fitness,
                                     "task": "descend" if args.descend else "climb",
                                     "fitness": best.fitness,
                                     "training_stairs": [s.name for s in stairs],
                                     "fresh_random_per_generation": args.fresh_random,
                                     "validation_stairs": len(validation),
                                     "validation_success": best.validation_success,
                                     "command": "train_climber " + " ".join(raw)})
        print(f"weights: {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
