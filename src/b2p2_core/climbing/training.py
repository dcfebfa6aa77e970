"""Training the thesis network: fitness (5.4), the thesis GA (Algorithms 7-8) and CMA-ES.

Both optimisers see the same simulator, stair, sensor noise (common random numbers: one
noise seed per generation, shared by the whole population) and budget (generations x
population evaluations), so their learning curves compare directly.

Parallel evaluation: ``workers=N`` splits each generation's batch into N contiguous
chunks; the training process simulates the first one and N - 1 worker processes
(started once per training run) the others. The simulator's
rows do not depend on the batch they run in, so the results are bit-identical to
``workers=1`` (in-process).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..stairs import NAMED_STAIRS, Stair
from .model import PlanarRobot
from .network import N_WEIGHTS, NetworkPolicy, NetworkSpec
from .simulator import SimConfig, SimResult, simulate
from .stairsets import GRID_RISES, GRID_RUNS, StairBatch, random_stairs


@dataclass(frozen=True)
class FitnessSpec:
    """Constants of (5.4); the thesis fixes them per stair without giving values."""

    s_beta: float = 1.2  # rad, Seuil_beta: bonus if the max inclination stays below
    s_beta_rate: float = 3.0  # rad/s, Seuil_beta_dot
    k_energy: float = 300.0  # per (rad per step) of mean |delta theta|
    tip_penalty: float = 200.0  # deviation: a tip-over costs this much (the thesis is silent)


def fitness(res: SimResult, spec: FitnessSpec = FitnessSpec()) -> np.ndarray:
    """(5.4): 100 x/x_max + 100 (S_b - b_max)/S_b + 100 (S_bd - bd_max)/S_bd - k mean|dtheta|.

    Deviations (documented): the two bonus/malus terms are multiplied by x/x_max, a
    success (whole stair climbed) adds 100 and a tip-over subtracts ``tip_penalty``.
    """
    p = res.progress
    # deviation: the bonus/malus terms are weighted by the progress, otherwise a robot
    # that never leaves the floor (beta_max = 0) out-scores every climber
    f = (100.0 * p
         + p * 100.0 * (spec.s_beta - res.beta_max) / spec.s_beta
         + p * 100.0 * (spec.s_beta_rate - res.beta_rate_max) / spec.s_beta_rate
         - spec.k_energy * res.theta_move_mean
         + 100.0 * res.success)
    return f - spec.tip_penalty * res.tipped


#: Populations smaller than this (rows = individuals x stairs) are evaluated in-process
#: when the number of workers is left to its default: a worker start costs more.
MIN_ROWS_FOR_WORKERS = 32


def default_workers() -> int:
    """Processes used to evaluate a population by default: the idle usable cores, 1 to 2.

    Idle cores = usable cores (``sched_getaffinity``) minus the 1-minute load average,
    rounded. Why at most 2, and only on idle cores: the simulator's cost per step is
    mostly a fixed numpy call overhead, and each process pays it for every step of the
    slowest robot of its chunk, so two processes burn ~40 % more CPU in total than one
    (measured: 40 x 100 GA, ~59 s CPU in-process vs ~81 s over two). They halve the wall
    time of the per-robot work only when the second core is free; on a machine already
    busy they just compete with the other jobs. Pass ``workers`` explicitly to override.
    """
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    try:
        idle = n - int(round(os.getloadavg()[0]))
    except OSError:  # pragma: no cover - no load average
        idle = n
    return max(1, min(2, n, idle))


def merge_results(parts: Sequence[SimResult]) -> SimResult:
    """Concatenate per-element results of consecutive chunks (traces are not merged)."""
    if len(parts) == 1:
        return parts[0]
    kw = {f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(SimResult) if f.name != "trace"}
    return SimResult(**kw, trace=None)


def _take(res: SimResult, idx: np.ndarray) -> SimResult:
    """The per-element results in the order ``idx`` (traces are not kept)."""
    kw = {f.name: getattr(res, f.name)[idx] for f in fields(SimResult) if f.name != "trace"}
    return SimResult(**kw, trace=None)


# --- worker side ---------------------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _watch_parent(parent_pid: int) -> None:  # pragma: no cover - runs in the workers
    """Exit the worker if the training process is gone (killed without clean-up)."""
    while True:
        time.sleep(0.5)
        try:
            os.kill(parent_pid, 0)
        except ProcessLookupError:
            os._exit(3)
        except PermissionError:
            pass


def _worker_init(model: PlanarRobot, cfg: SimConfig, net: NetworkSpec, descend: bool,
                 parent_pid: int) -> None:  # pragma: no cover
    # Ctrl-C goes to the whole process group: the training process handles it (and
    # stops the workers); a worker must not die half-way through a chunk on its own.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER.update(model=model, cfg=cfg, net=net, descend=descend)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def _simulate_chunk(weights: np.ndarray, stairs: Sequence[Stair], noise_seed: int) -> tuple[SimResult, float]:  # pragma: no cover
    c0 = time.process_time()
    res = simulate(NetworkPolicy(weights, _WORKER["net"]), StairBatch.of(stairs, _WORKER["descend"]), _WORKER["model"],
                   _WORKER["cfg"], noise_seeds=noise_seed)
    return res, time.process_time() - c0


class _Workers:
    """N - 1 worker processes; the caller's process simulates the first chunk itself."""

    def __init__(self, n: int, model: PlanarRobot, cfg: SimConfig, net: NetworkSpec, descend: bool) -> None:
        self.n = n
        # fork (fast, nothing re-imported, works from any script) while this process has
        # no other thread; forkserver otherwise (forking a multi-threaded process can
        # deadlock the child; forkserver re-imports the main module, which then needs
        # the ``if __name__ == "__main__"`` guard, as the CLIs have).
        single = threading.active_count() == 1
        self.method = "fork" if single and "fork" in multiprocessing.get_all_start_methods() else "forkserver"
        ctx = multiprocessing.get_context(self.method)
        if self.method == "forkserver":
            ctx.set_forkserver_preload(["b2p2_core.climbing.training"])
        self.pool = ProcessPoolExecutor(max_workers=n - 1, mp_context=ctx, initializer=_worker_init,
                                        initargs=(model, cfg, net, descend, os.getpid()))
        try:
            # start the workers now (before a progress bar or other threads exist)
            for fu in [self.pool.submit(os.getpid) for _ in range(n - 1)]:
                fu.result()
        except BaseException:
            self.close(abort=True)
            raise

    def submit(self, weights: np.ndarray, stairs: Sequence[Stair], noise_seed: int) -> Future:
        return self.pool.submit(_simulate_chunk, weights, stairs, noise_seed)

    def close(self, abort: bool = False) -> None:
        """Stop the workers: after the queued work, or at once (``abort``: Ctrl-C, errors)."""
        procs = list((getattr(self.pool, "_processes", None) or {}).values())
        if abort:
            self.pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                if p.is_alive():
                    p.terminate()
            for p in procs:
                p.join(timeout=5.0)
                if p.is_alive():  # pragma: no cover - did not stop on SIGTERM
                    p.kill()
                    p.join(timeout=5.0)
        else:
            self.pool.shutdown(wait=True)


#: The default training stairs: the thesis's training stair (§5.5, its highest rise 0.20 m) and,
#: a deviation, a single 0.25 m step, the highest rise of the Fig. 5.21 grid. Without it the
#: networks never raise the front part for a riser higher than the training stair's, and stop
#: under every 0.25 m nosing (b2p2_control/doc/stair_climbing.md, "Training").
DEFAULT_TRAINING_STAIRS = ("thesis_training", "curb_025")

#: The descent network's default training stairs, gone down: the climbing ones and a steep flight
#: (0.23 m rises on 0.17 m runs, 54 deg; not a cell of the grid): going down, the steep
#: flights are where the nose drops furthest over each nosing.
DEFAULT_DESCENT_TRAINING_STAIRS = (*DEFAULT_TRAINING_STAIRS, "6x0.23x0.17")

#: The descent's simulation: the stair_climber's ``descent_speed`` (0.15 m/s)
DESCENT_SIM = SimConfig(speed=0.15)


@dataclass
class Evaluator:
    """Evaluates populations of weight vectors on a set of training stairs."""

    stairs: Sequence[Stair] = tuple(NAMED_STAIRS[n] for n in DEFAULT_TRAINING_STAIRS)
    model: PlanarRobot = field(default_factory=PlanarRobot.from_robot)
    cfg: SimConfig = field(default_factory=SimConfig)
    net: NetworkSpec = field(default_factory=NetworkSpec)
    fit: FitnessSpec = field(default_factory=FitnessSpec)
    #: deviation (off by default): this many fresh random stairs per generation, drawn
    #: from the generation's seed (disjoint from the benchmark's), added to the training set
    fresh_random: int = 0
    #: deviation (off by default): model selection on a validation set. The best individual
    #: of every generation (the "hall of fame", duplicates dropped) is run once, at the end,
    #: on these stairs (disjoint from the benchmark's unseen set), and the one climbing most of
    #: them is returned (ties: the higher training fitness) instead of the best training
    #: fitness. The thesis keeps the best training individual.
    validation: Sequence[Stair] = field(default_factory=lambda: default_validation_stairs())
    #: go down every stair (training and validation) instead of climbing it: the robot starts
    #: on the top landing facing down (``StairBatch.descending_from``); pair it with
    #: ``net=network.DESCENT_NETWORK`` and ``cfg=DESCENT_SIM``
    descend: bool = False
    evaluations: int = 0
    #: CPU seconds spent in worker processes (the training process's own CPU not included)
    worker_cpu: float = 0.0
    _workers: _Workers | None = field(default=None, init=False, repr=False, compare=False)

    @contextlib.contextmanager
    def parallel(self, workers: int | None = None, rows: int | None = None) -> Iterator[Evaluator]:
        """Evaluate in ``workers`` processes inside the ``with`` block (None: :func:`default_workers`,
        in-process if the batch has fewer than MIN_ROWS_FOR_WORKERS ``rows``). The workers
        start once here and are stopped on leaving the block, at once on an exception
        (KeyboardInterrupt included)."""
        n = default_workers() if workers is None else int(workers)
        if n < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        if workers is None and rows is not None and rows < MIN_ROWS_FOR_WORKERS:
            n = 1
        if n == 1 or self._workers is not None:
            yield self
            return
        self._workers = _Workers(n, self.model, self.cfg, self.net, self.descend)
        ok = False
        try:
            yield self
            ok = True
        finally:
            w, self._workers = self._workers, None
            w.close(abort=not ok)

    def __call__(self, pop: np.ndarray, noise_seed: int) -> tuple[np.ndarray, SimResult]:
        """Mean fitness over the stairs for each row of ``pop`` (N, 15)."""
        pop = np.atleast_2d(pop)
        stairs = list(self.stairs)
        if self.fresh_random:
            stairs += random_stairs(self.fresh_random, seed=9_000_000 + noise_seed)
        n, s = pop.shape[0], len(stairs)
        rows = [st for st in stairs for _ in range(n)]
        w = np.tile(pop, (s, 1))
        if self._workers is None or len(rows) < 2:
            res = simulate(NetworkPolicy(w, self.net), StairBatch.of(rows, self.descend), self.model, self.cfg,
                           noise_seeds=noise_seed)
        else:
            # rows dealt out in turn (row i to chunk i mod k), so that every chunk gets its share
            # of each stair: a chunk runs as long as its slowest robot, and a short stair (the
            # curb) in a chunk of its own would leave that process idle
            k = min(self._workers.n, len(rows))
            order = np.argsort(np.arange(len(rows)) % k, kind="stable")
            w, rows = w[order], [rows[i] for i in order]
            cuts = np.linspace(0, len(rows), k + 1).round().astype(int)
            futs = [self._workers.submit(w[i:j], rows[i:j], noise_seed) for i, j in zip(cuts[1:-1], cuts[2:])]
            i, j = cuts[0], cuts[1]
            first = simulate(NetworkPolicy(w[i:j], self.net), StairBatch.of(rows[i:j], self.descend), self.model,
                             self.cfg, noise_seeds=noise_seed)
            parts = [first]
            for fu in futs:
                r, cpu = fu.result()
                parts.append(r)
                self.worker_cpu += cpu
            res = _take(merge_results(parts), np.argsort(order, kind="stable"))
        f = fitness(res, self.fit).reshape(s, n).mean(0)
        self.evaluations += n
        return f, res

    def validate(self, cands: np.ndarray, noise_seed: int = 777) -> np.ndarray:
        """Success rate of each row of ``cands`` (N, 15) over the validation stairs, [0, 1]."""
        cands = np.atleast_2d(cands)
        stairs = list(self.validation)
        n, s = cands.shape[0], len(stairs)
        rows = [st for st in stairs for _ in range(n)]
        res = simulate(NetworkPolicy(np.tile(cands, (s, 1)), self.net), StairBatch.of(rows, self.descend), self.model,
                       self.cfg, noise_seeds=noise_seed)  # not counted in ``evaluations`` (the search's budget)
        return res.success.reshape(s, n).mean(0)


VALIDATION_SEED = 31337  # random_stairs seed of the validation set (benchmark: 424242; fresh: 9 000 000 +)
WIDE_VALIDATION_SEED = 31338  # the second half: stairs of the grid's domain
VALIDATION_STAIRS = 12


def default_validation_stairs(n: int = VALIDATION_STAIRS) -> tuple[Stair, ...]:
    """The default validation set, disjoint from every evaluation set: ``2 n`` random stairs.

    ``n`` of the benchmark's random-stair distribution (rise 0.10-0.22 m, run 0.22-0.32 m) and
    ``n`` of the grid's domain (rise 0.10-0.25 m, run 0.15-0.30 m, other seed): random stairs,
    not the grid's. With the first half only, the selection never saw a riser above 0.22 m and
    returned networks that stall under the grid's 0.25 m nosings (GA median 12/16 on the grid).
    """
    if n <= 0:
        return ()
    grid = {"rise": (min(GRID_RISES), max(GRID_RISES)), "run": (min(GRID_RUNS), max(GRID_RUNS))}
    return tuple(random_stairs(n, seed=VALIDATION_SEED)) + tuple(random_stairs(n, seed=WIDE_VALIDATION_SEED, **grid))


@dataclass
class History:
    """Per generation: (generation, mean fitness, best fitness, best-so-far, success rate, evals, wall s)."""

    rows: list[tuple[int, float, float, float, float, int, float]] = field(default_factory=list)
    #: the best-so-far individual after each generation (15 weights), for curves of its
    #: success against evaluations on stairs the search does not see
    best_weights: list[np.ndarray] = field(default_factory=list)

    def curve(self) -> list[tuple[int, float, float]]:
        return [(r[0], r[1], r[2]) for r in self.rows]

    def evals_to_reach(self, target: float) -> int | None:
        for r in self.rows:
            if r[3] >= target:
                return r[5]
        return None


@dataclass
class TrainResult:
    method: str
    seed: int
    weights: np.ndarray
    best_fitness: float  # the best training fitness the search reached (the learning curve's end)
    history: History
    wall_time: float
    evaluations: int
    #: CPU seconds of the training process plus those of its evaluation workers
    cpu_time: float = 0.0
    workers: int = 1
    #: training fitness of the returned ``weights`` (= best_fitness without a validation set)
    fitness: float = float("nan")
    #: with a validation set: the returned individual's success rate on it (else None)
    validation_success: float | None = None
    validation_candidates: int = 0


class _Run:
    """Bookkeeping shared by the optimisers: best so far, learning curve, timing, result."""

    def __init__(self, method: str, seed: int, evaluator: Evaluator, best_w: np.ndarray,
                 callback: Callable[[int, History], None] | None) -> None:
        self.method, self.seed, self.evaluator, self.callback = method, seed, evaluator, callback
        self.hist = History()
        self.best_w, self.best_f = best_w.copy(), -np.inf
        self.t0, self.c0 = time.perf_counter(), time.process_time()
        self.w0 = evaluator.worker_cpu
        self.start_evals = evaluator.evaluations
        self.fame: list[tuple[np.ndarray, float]] = []  # best of each generation

    def record(self, gen: int, pop: np.ndarray, f: np.ndarray, res: Any) -> int:
        """Log generation ``gen``; returns the index of its best individual."""
        k = int(np.argmax(f))
        if not any(np.array_equal(pop[k], w) for w, _ in self.fame):
            self.fame.append((pop[k].copy(), float(f[k])))
        if f[k] > self.best_f:
            self.best_f, self.best_w = float(f[k]), pop[k].copy()
        self.hist.rows.append((gen, float(f.mean()), float(f[k]), self.best_f, float(res.success.mean()),
                               self.evaluator.evaluations - self.start_evals, time.perf_counter() - self.t0))
        self.hist.best_weights.append(self.best_w.copy())
        if self.callback:
            self.callback(gen, self.hist)
        return k

    def result(self) -> TrainResult:
        ws = self.evaluator._workers
        best_w, sel_f, vs = self.best_w, self.best_f, None
        if self.evaluator.validation and self.fame:
            cands = np.array([w for w, _ in self.fame])
            fits = np.array([fv for _, fv in self.fame])
            rate = self.evaluator.validate(cands)
            k = int(np.lexsort((fits, rate))[-1])  # highest validation success, then training fitness
            best_w, sel_f, vs = cands[k].copy(), float(fits[k]), float(rate[k])
        return TrainResult(self.method, self.seed, best_w, self.best_f, self.hist,
                           time.perf_counter() - self.t0, self.evaluator.evaluations - self.start_evals,
                           time.process_time() - self.c0 + self.evaluator.worker_cpu - self.w0,
                           workers=1 if ws is None else ws.n, fitness=sel_f, validation_success=vs,
                           validation_candidates=len(self.fame) if self.evaluator.validation else 0)


def roulette_reproduction(pop: np.ndarray, f: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Algorithm 8: every gene of every new individual drawn from a per-gene roulette.

    Each individual occupies a share of each gene's wheel proportional to its fitness.
    (5.4) can be negative, so the wheel uses f - min(f) + 1e-9 (documented deviation:
    the thesis's tables of f_z repetitions assume f_z >= 0).
    """
    n, g = pop.shape
    w = f - f.min() + 1e-9
    p = w / w.sum()
    donors = rng.choice(n, size=(n, g), p=p)
    return pop[donors, np.arange(g)[None, :]]


def train_ga(evaluator: Evaluator, seed: int, generations: int = 40, popsize: int = 100,
             mutation_rate: float = 0.10, callback: Callable[[int, History], None] | None = None,
             workers: int | None = None) -> TrainResult:
    """The thesis GA (Algorithms 7-8): U[-1, 1] genes, per-gene roulette, elitism, 10 % mutation.

    ``workers``: evaluation processes (see :meth:`Evaluator.parallel`); the result does not depend on it.
    """
    with evaluator.parallel(workers, rows=popsize * len(evaluator.stairs)):
        rng = np.random.default_rng(seed)
        pop = rng.uniform(-1.0, 1.0, (popsize, N_WEIGHTS))
        run = _Run("ga", seed, evaluator, pop[0], callback)
        for gen in range(generations):
            f, res = evaluator(pop, noise_seed=seed * 10007 + gen)
            k = run.record(gen, pop, f, res)
            if gen == generations - 1:
                break
            new = roulette_reproduction(pop, f, rng)
            new[0] = pop[k]  # elitism: the best individual kept as is
            n_mut = int(round(mutation_rate * popsize))
            who = rng.choice(np.arange(1, popsize), size=n_mut, replace=False)
            gene = rng.integers(0, N_WEIGHTS, size=n_mut)
            new[who, gene] = rng.uniform(-1.0, 1.0, size=n_mut)
            pop = new
        return run.result()


def train_cmaes(evaluator: Evaluator, seed: int, generations: int = 40, popsize: int = 100,
                sigma0: float = 0.5, callback: Callable[[int, History], None] | None = None,
                workers: int | None = None) -> TrainResult:
    """CMA-ES (pycma) on the same simulator, stair, noise and budget; genes bounded to [-1, 1]."""
    import cma  # here, not at the top: it loads scipy.stats (2 s), which nothing else of the climber needs

    with evaluator.parallel(workers, rows=popsize * len(evaluator.stairs)):
        opts = cma.CMAOptions()
        opts.set({"popsize": popsize, "seed": seed + 1, "bounds": [-1.0, 1.0], "verbose": -9,
                  "maxiter": generations, "tolfun": 0, "tolx": 0, "tolflatfitness": 10**9, "tolstagnation": 10**9})
        x0 = np.random.default_rng(seed).uniform(-0.5, 0.5, N_WEIGHTS)
        es = cma.CMAEvolutionStrategy(x0, sigma0, opts)
        run = _Run("cmaes", seed, evaluator, x0, callback)
        for gen in range(generations):
            pop = np.asarray(es.ask())
            f, res = evaluator(pop, noise_seed=seed * 10007 + gen)
            es.tell(list(pop), list(-f))
            run.record(gen, pop, f, res)
        return run.result()


def train(method: str, evaluator: Evaluator, seed: int, generations: int = 40, popsize: int = 100,
          callback: Callable[[int, History], None] | None = None, workers: int | None = None) -> TrainResult:
    """Run ``method`` ("ga" or "cmaes"). ``workers``: evaluation processes, None = :func:`default_workers`
    (in-process for tiny batches), 1 = in-process; the result is the same for every value."""
    if method == "ga":
        return train_ga(evaluator, seed, generations, popsize, callback=callback, workers=workers)
    if method == "cmaes":
        return train_cmaes(evaluator, seed, generations, popsize, callback=callback, workers=workers)
    raise ValueError(f"unknown method {method!r} (ga, cmaes)")
