"""Training the thesis network: fitness (5.4), the thesis GA (Algorithms 7-8) and CMA-ES.

Both optimisers see the same simulator, stair, sensor noise (common random numbers: one
noise seed per generation, shared by the whole population) and budget (generations x
population evaluations), so their learning curves compare directly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ..stairs import NAMED_STAIRS, Stair
from .model import PlanarRobot
from .network import N_WEIGHTS, NetworkPolicy, NetworkSpec
from .simulator import SimConfig, SimResult, simulate
from .stairsets import StairBatch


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


@dataclass
class Evaluator:
    """Evaluates populations of weight vectors on a set of training stairs."""

    stairs: Sequence[Stair] = (NAMED_STAIRS["thesis_training"],)
    model: PlanarRobot = field(default_factory=PlanarRobot.from_robot)
    cfg: SimConfig = field(default_factory=SimConfig)
    net: NetworkSpec = field(default_factory=NetworkSpec)
    fit: FitnessSpec = field(default_factory=FitnessSpec)
    #: deviation (off by default): this many fresh random stairs per generation, drawn
    #: from the generation's seed (disjoint from the benchmark's), added to the training set
    fresh_random: int = 0
    evaluations: int = 0

    def __call__(self, pop: np.ndarray, noise_seed: int) -> tuple[np.ndarray, SimResult]:
        """Mean fitness over the stairs for each row of ``pop`` (N, 15)."""
        pop = np.atleast_2d(pop)
        stairs = list(self.stairs)
        if self.fresh_random:
            from .stairsets import random_stairs

            stairs += random_stairs(self.fresh_random, seed=9_000_000 + noise_seed)
        n, s = pop.shape[0], len(stairs)
        batch = StairBatch.from_stairs([st for st in stairs for _ in range(n)])
        w = np.tile(pop, (s, 1))
        res = simulate(NetworkPolicy(w, self.net), batch, self.model, self.cfg, noise_seeds=noise_seed)
        f = fitness(res, self.fit).reshape(s, n).mean(0)
        self.evaluations += n
        return f, res


@dataclass
class History:
    """Per generation: (generation, mean fitness, best fitness, best-so-far, success rate, evals, wall s)."""

    rows: list[tuple[int, float, float, float, float, int, float]] = field(default_factory=list)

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
    best_fitness: float
    history: History
    wall_time: float
    evaluations: int
    cpu_time: float = 0.0


class _Run:
    """Bookkeeping shared by the optimisers: best so far, learning curve, timing, result."""

    def __init__(self, method: str, seed: int, evaluator: Evaluator, best_w: np.ndarray,
                 callback: Callable[[int, History], None] | None) -> None:
        self.method, self.seed, self.evaluator, self.callback = method, seed, evaluator, callback
        self.hist = History()
        self.best_w, self.best_f = best_w.copy(), -np.inf
        self.t0, self.c0 = time.perf_counter(), time.process_time()
        self.start_evals = evaluator.evaluations

    def record(self, gen: int, pop: np.ndarray, f: np.ndarray, res: Any) -> int:
        """Log generation ``gen``; returns the index of its best individual."""
        k = int(np.argmax(f))
        if f[k] > self.best_f:
            self.best_f, self.best_w = float(f[k]), pop[k].copy()
        self.hist.rows.append((gen, float(f.mean()), float(f[k]), self.best_f, float(res.success.mean()),
                               self.evaluator.evaluations - self.start_evals, time.perf_counter() - self.t0))
        if self.callback:
            self.callback(gen, self.hist)
        return k

    def result(self) -> TrainResult:
        return TrainResult(self.method, self.seed, self.best_w, self.best_f, self.hist,
                           time.perf_counter() - self.t0, self.evaluator.evaluations - self.start_evals,
                           time.process_time() - self.c0)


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
             mutation_rate: float = 0.10, callback: Callable[[int, History], None] | None = None) -> TrainResult:
    """The thesis GA (Algorithms 7-8): U[-1, 1] genes, per-gene roulette, elitism, 10 % mutation."""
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
                sigma0: float = 0.5, callback: Callable[[int, History], None] | None = None) -> TrainResult:
    """CMA-ES (pycma) on the same simulator, stair, noise and budget; genes bounded to [-1, 1]."""
    import cma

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
          callback: Callable[[int, History], None] | None = None) -> TrainResult:
    if method == "ga":
        return train_ga(evaluator, seed, generations, popsize, callback=callback)
    if method == "cmaes":
        return train_cmaes(evaluator, seed, generations, popsize, callback=callback)
    raise ValueError(f"unknown method {method!r} (ga, cmaes)")
