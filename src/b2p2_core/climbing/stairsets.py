"""Stair batches for the vectorised simulator, and the stair sets used for evaluation.

A :class:`StairBatch` turns a list of :class:`b2p2_core.stairs.Stair` (one per simulated
robot) into padded arrays of *columns*: the stair solid is the union of the columns
``x in [a, b], z <= h`` (flat ground before the first riser and the top landing extend
to infinity). Padding columns sit at x = +1e9 and never touch the robot.

:meth:`StairBatch.descending_from` builds the same stairs to be gone down in +x: the top landing
(at the stair's height) up to its edge at x = 0, the treads from the top one down, then the
ground on. ``first_riser`` is then the top edge and ``last_nosing`` the bottom one (the
edge over the ground), so that the simulator's start (the robot short of the first edge)
and goal (the rear axle past the last one) read the same both ways.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..stairs import Stair, Step

PAD_X = 1e9


def _columns(stairs: tuple[Stair, ...]) -> tuple[np.ndarray, ...]:
    """Padding columns for ``stairs`` (a, b, h of shape (B, steps + 1)) and zeroed last_nosing, n_steps (B,)."""
    if not stairs:
        raise ValueError("need at least one stair")
    ncol = max(len(s.steps) for s in stairs) + 1
    bsz = len(stairs)
    return (np.full((bsz, ncol), PAD_X), np.full((bsz, ncol), PAD_X), np.zeros((bsz, ncol)), np.zeros(bsz),
            np.zeros(bsz, dtype=int))


@dataclass(frozen=True)
class StairBatch:
    """Padded column arrays of B stairs: a, b, h of shape (B, C), plus per-stair facts."""

    a: np.ndarray
    b: np.ndarray
    h: np.ndarray
    first_riser: np.ndarray  # (B,) x of the first riser, m
    last_nosing: np.ndarray  # (B,) x of the last nosing, m
    n_steps: np.ndarray  # (B,) int
    stairs: tuple[Stair, ...]
    descending: bool = False  # the stairs are gone down in +x (:meth:`descending_from`)

    @property
    def size(self) -> int:
        return int(self.a.shape[0])

    @classmethod
    def from_stairs(cls, stairs: Sequence[Stair]) -> StairBatch:
        stairs = tuple(stairs)
        a, b, h, last, n = _columns(stairs)
        first = np.zeros(len(stairs))
        for k, s in enumerate(stairs):
            x, z = s.approach, 0.0
            a[k, 0], b[k, 0], h[k, 0] = -PAD_X, s.approach, 0.0
            first[k] = s.approach
            for i, st in enumerate(s.steps):
                z += st.rise
                a[k, i + 1] = x
                x += st.run + st.landing
                b[k, i + 1] = x
                h[k, i + 1] = z
                last[k] = a[k, i + 1]
            if s.steps:
                b[k, len(s.steps)] = PAD_X  # the top landing goes on
            else:
                b[k, 0] = PAD_X
                last[k] = s.approach
            n[k] = len(s.steps)
        return cls(a=a, b=b, h=h, first_riser=first, last_nosing=last, n_steps=n, stairs=stairs)

    @classmethod
    def descending_from(cls, stairs: Sequence[Stair]) -> StairBatch:
        """The stairs to go down in +x: top landing to x = 0, the treads from the top one down, the ground.

        A stair of n steps gives n + 1 columns, as climbing: the top landing, the n - 1 treads
        between the drops (tread i keeps its run and landing) and the ground after the last drop.
        """
        stairs = tuple(stairs)
        a, b, h, last, n = _columns(stairs)
        for k, s in enumerate(stairs):
            z = float(sum(st.rise for st in s.steps))
            a[k, 0], b[k, 0], h[k, 0] = -PAD_X, 0.0, z
            x = 0.0
            for i, st in enumerate(reversed(s.steps)):  # each drop, from the top one down
                z -= st.rise
                lower = s.steps[len(s.steps) - 2 - i] if i < len(s.steps) - 1 else None
                width = PAD_X if lower is None else lower.run + lower.landing
                a[k, i + 1], b[k, i + 1], h[k, i + 1] = x, (PAD_X if lower is None else x + width), (0.0 if lower is None else z)
                last[k] = x
                x += 0.0 if lower is None else width
            if not s.steps:
                b[k, 0] = PAD_X
            n[k] = len(s.steps)
        return cls(a=a, b=b, h=h, first_riser=np.zeros(len(stairs)), last_nosing=last, n_steps=n,
                   stairs=stairs, descending=True)

    @classmethod
    def of(cls, stairs: Sequence[Stair], descending: bool = False) -> StairBatch:
        """The batch of ``stairs`` to climb (:meth:`from_stairs`) or to go down (:meth:`descending_from`)."""
        return cls.descending_from(stairs) if descending else cls.from_stairs(stairs)

    def rows(self, idx: np.ndarray) -> StairBatch:
        """The rows ``idx`` of the arrays (the simulator's active robots; no Stair objects kept)."""
        return StairBatch(a=self.a[idx], b=self.b[idx], h=self.h[idx], first_riser=self.first_riser[idx],
                          last_nosing=self.last_nosing[idx], n_steps=self.n_steps[idx], stairs=(),
                          descending=self.descending)

    def repeat(self, count: int) -> StairBatch:
        """Each stair ``count`` times in a row (for population x stair products)."""
        return StairBatch.of([s for s in self.stairs for _ in range(count)], self.descending)

    def tile(self, count: int) -> StairBatch:
        """The whole list ``count`` times."""
        return StairBatch.of(list(self.stairs) * count, self.descending)


#: Fig. 5.21, physical reading (m): the grid's runs and rises
GRID_RUNS = (0.15, 0.20, 0.25, 0.30)
GRID_RISES = (0.10, 0.15, 0.20, 0.25)


def thesis_grid(steps: int = 6) -> list[Stair]:
    """The 4 x 4 grid of Fig. 5.21, PHYSICAL reading: runs 0.15-0.30 m x rises 0.10-0.25 m.

    The thesis's table header reads "rise \\ run" with rows 15-30 cm and columns
    10-25 cm, but a 10 cm tread cannot carry the robot; the physical reading swaps them
    (its one failure is then the steepest cell, run 0.15 x rise 0.25). Each stair has
    ``steps`` steps (the thesis does not say how many).
    """
    out = []
    for run in GRID_RUNS:
        for rise in GRID_RISES:
            out.append(Stair(steps=tuple(Step(rise, run) for _ in range(steps)),
                             approach=1.0, top=1.5, name=f"grid_run{run:.2f}_rise{rise:.2f}"))
    return out


def random_stairs(count: int, seed: int, rise: tuple[float, float] = (0.10, 0.22),
                  run: tuple[float, float] = (0.22, 0.32), steps: tuple[int, int] = (5, 12),
                  jitter_rise: float = 0.01, jitter_run: float = 0.015) -> list[Stair]:
    """Random stairs: nominal (rise, run) drawn per stair, each step jittered uniformly.

    Rises and runs of the jittered steps stay inside the given bounds; the number of
    steps is drawn in [steps[0], steps[1]] inclusive. Deterministic for a seed.
    """
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        n = int(rng.integers(steps[0], steps[1] + 1))
        r0 = rng.uniform(*rise)
        t0 = rng.uniform(*run)
        rs = np.clip(r0 + rng.uniform(-jitter_rise, jitter_rise, n), *rise)
        ts = np.clip(t0 + rng.uniform(-jitter_run, jitter_run, n), *run)
        out.append(Stair(steps=tuple(Step(float(a), float(b)) for a, b in zip(rs, ts)),
                         approach=1.0, top=1.5, name=f"random_{seed}_{k}"))
    return out


#: the acceptance domain of the climber: the grid's rises and runs and beyond
DOMAIN_RISE = (0.10, 0.25)
DOMAIN_RUN = (0.15, 0.32)


def domain_stairs(count: int, seed: int, landing_share: float = 0.3, landing: tuple[float, float] = (0.4, 1.0),
                  steps: tuple[int, int] = (4, 10)) -> list[Stair]:
    """Random stairs of the grid's domain and beyond (rises 0.10-0.25 m, runs 0.15-0.32 m):
    :func:`random_stairs` over :data:`DOMAIN_RISE` x :data:`DOMAIN_RUN`, and on a share of
    them one intermediate landing (``landing`` m) after a random step. Deterministic for a seed."""
    base = random_stairs(count, seed, rise=DOMAIN_RISE, run=DOMAIN_RUN, steps=steps)
    rng = np.random.default_rng(seed + 7919)
    out = []
    for k, st in enumerate(base):
        s = list(st.steps)
        if len(s) > 2 and rng.uniform() < landing_share:
            i = int(rng.integers(1, len(s) - 1))
            s[i] = Step(s[i].rise, s[i].run, float(rng.uniform(*landing)))
        out.append(Stair(steps=tuple(s), approach=st.approach, top=st.top, name=f"domain_{seed}_{k}"))
    return out


#: the hard set's thirds: (rise, run) ranges in m and (rise, run) jitter in m
HARD_KINDS = {"high": ((0.22, 0.27), (0.22, 0.32), (0.01, 0.015)),
              "steep": ((0.18, 0.25), (0.15, 0.19), (0.01, 0.015)),
              "irregular": ((0.12, 0.26), (0.15, 0.32), (0.04, 0.05))}


def hard_stairs(count: int, seed: int, steps: tuple[int, int] = (3, 8)) -> list[Stair]:
    """Stairs at the quasi-static model's limits, in thirds (:data:`HARD_KINDS`): high risers
    (0.22-0.27 m), steep flights (runs 0.15-0.19 m under 0.18-0.25 m risers) and irregular ones
    (each step's rise jittered by up to 4 cm and its run by 5 cm). Deterministic for a seed."""
    out: list[Stair] = []
    kinds = list(HARD_KINDS.items())
    for i, (kind, (rise, run, (jr, jt))) in enumerate(kinds):
        n = count // len(kinds) + (1 if i < count % len(kinds) else 0)
        for st in random_stairs(n, seed * 10 + i, rise=rise, run=run, steps=steps, jitter_rise=jr, jitter_run=jt):
            out.append(Stair(steps=st.steps, approach=st.approach, top=st.top, name=f"hard_{kind}_{seed}_{len(out)}"))
    return out
