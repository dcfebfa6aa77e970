"""Evaluating a controller on stair sets: one stair, the thesis grid (Fig. 5.21), random stairs."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..stairs import Stair
from .model import PlanarRobot
from .network import NetworkPolicy
from .simulator import SimConfig, SimResult, simulate
from .stairsets import GRID_RISES, GRID_RUNS, StairBatch


@dataclass
class Evaluation:
    stairs: tuple[Stair, ...]
    result: SimResult

    @property
    def success_rate(self) -> float:
        return float(self.result.success.mean())

    @property
    def tipovers(self) -> int:
        return int(self.result.tipped.sum())

    def table(self) -> str:
        r = self.result
        lines = [f"{'stair':<32} {'steps':>5} {'climbed':>7} {'result':>8} {'beta_max':>8} {'rate_max':>8} {'time':>6}",
                 "-" * 80]
        for i, s in enumerate(self.stairs):
            outcome = ("OK" if r.success[i] else "TIPPED" if r.tipped[i] else "ABORTED" if r.aborted[i]
                       else "STUCK" if r.stuck[i] else "BUDGET")
            lines.append(f"{(s.name or 'stair')[:32]:<32} {len(s.steps):>5} {int(r.steps_climbed[i]):>7} {outcome:>8} "
                         f"{np.degrees(r.beta_max[i]):>7.1f}° {np.degrees(r.beta_rate_max[i]):>6.0f}°/s {r.time[i]:>5.1f}s")
        lines.append("-" * 80)
        lines.append(f"success {int(r.success.sum())}/{len(self.stairs)} ({100 * self.success_rate:.1f} %), "
                     f"tip-overs {self.tipovers}, aborted by the safety margin {int(r.aborted.sum())}")
        return "\n".join(lines)


def evaluate(policy, stairs: Sequence[Stair], model: PlanarRobot | None = None, cfg: SimConfig | None = None,
             noise_seed: int | None = 0, record: bool = False, descend: bool = False) -> Evaluation:
    """Run ``policy`` (a batch policy, weights (15,) or a function) on every stair at once
    (``descend``: down each stair from its top landing, ``StairBatch.descending_from``)."""
    stairs = tuple(stairs)
    if isinstance(policy, np.ndarray):
        policy = NetworkPolicy(np.tile(policy.reshape(1, -1), (len(stairs), 1)))
    elif isinstance(policy, NetworkPolicy) and policy.weights.shape[0] == 1:
        policy = NetworkPolicy(np.tile(policy.weights, (len(stairs), 1)), policy.spec)
    seeds = None if noise_seed is None else noise_seed * 1000 + np.arange(len(stairs))
    res = simulate(policy, StairBatch.of(stairs, descend), model, cfg, noise_seeds=seeds, record=record)
    return Evaluation(stairs, res)


def grid_table(ev: Evaluation) -> str:
    """Fig. 5.21 layout (physical reading): rows = rise, columns = run."""
    return grid_layout({(s.steps[0].run, s.steps[0].rise): bool(ev.result.success[i]) for i, s in enumerate(ev.stairs)})


def grid_layout(success: dict[tuple[float, float], bool]) -> str:
    """Fig. 5.21 layout of ``{(run, rise): success}`` (m): rows = rise, columns = run."""
    runs, rises = GRID_RUNS, GRID_RISES
    ok = {(round(run, 3), round(rise, 3)): v for (run, rise), v in success.items()}
    lines = ["rise \\ run " + "".join(f"{int(r * 100):>6} cm" for r in runs)]
    for rise in rises:
        lines.append(f"{int(rise * 100):>6} cm  " + "".join(f"{('OK' if ok.get((run, rise)) else 'NOK'):>9}" for run in runs))
    return "\n".join(lines)
