"""Work, memory and time budget of one paving (so one request cannot hang or exhaust a process).

The number of envelopes grows factorially with the wheels (4.15: 2, 14, 74, 394, 2 344, 16 036,
125 628 for 3..9 wheels), the evaluation cost of a box is proportional to it, and the number of
boxes grows like (1/epsilon)^(2n). A paving is therefore bounded three ways:

* ``max_envelopes``: checked before anything is compiled (the compiled model and the evaluator's
  per-chunk arrays are proportional to it);
* ``max_boxes``: boxes *evaluated in total* (not only the frontier of one generation). Every box
  the paving stores (inner, boundary, frontier) was evaluated once, so this bounds the work and,
  with :func:`bytes_per_box`, the memory; ``max_bytes`` lowers the box limit accordingly;
* ``max_seconds``: wall time, checked after every evaluated chunk (a fraction of a second).

Exceeding any of them raises :class:`PavingTooLarge` (the planner node answers MALFORMED_REQUEST
"too large: ..."), leaving nothing behind.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

DEFAULT_MAX_BOXES = 20_000_000
DEFAULT_MAX_BYTES = 4 << 30  # 4 GiB
DEFAULT_MAX_ENVELOPES = 2_400  # up to 7 wheels (5 stages): 2 344 envelopes


class PavingTooLarge(RuntimeError):
    """A paving would exceed its budget (envelopes, boxes, memory or time)."""


def bytes_per_box(dim: int, n_envelopes: int) -> int:
    """Conservative memory per evaluated box, bytes: lo + hi (float64) and cuts (int16) of the
    box, times 3 (the frontier, its bisected copy and the stored result), plus one flag per
    envelope (the ``possible`` matrix)."""
    return 3 * (2 * dim * 8 + 2 * dim) + n_envelopes


@dataclass(frozen=True)
class PavingBudget:
    """Limits of one paving; see the module docstring."""

    max_boxes: int = DEFAULT_MAX_BOXES
    max_seconds: float = math.inf
    max_bytes: float = DEFAULT_MAX_BYTES
    max_envelopes: int = DEFAULT_MAX_ENVELOPES

    def box_limit(self, dim: int, n_envelopes: int) -> int:
        """Boxes that may be evaluated: min(max_boxes, max_bytes / bytes_per_box)."""
        return int(min(self.max_boxes, self.max_bytes // bytes_per_box(dim, n_envelopes)))

    def check_envelopes(self, n_envelopes: int, n_wheels: int) -> None:
        if n_envelopes > self.max_envelopes:
            raise PavingTooLarge(f"{n_wheels} wheels have {n_envelopes} envelopes, more than "
                                 f"max_envelopes={self.max_envelopes}")

    def start(self) -> BudgetClock:
        return BudgetClock(self, time.perf_counter())


@dataclass
class BudgetClock:
    """A running budget: counts evaluated boxes, watches the deadline."""

    budget: PavingBudget
    t0: float
    evaluated: int = 0

    def charge(self, boxes: int, limit: int) -> None:
        """Before evaluating ``boxes`` more boxes (limit from :meth:`PavingBudget.box_limit`)."""
        if self.evaluated + boxes > limit:
            raise PavingTooLarge(f"the paving would evaluate more than {limit} boxes (max_boxes="
                                 f"{self.budget.max_boxes}, max_bytes={self.budget.max_bytes:.3g}): "
                                 "raise epsilon")
        self.evaluated += boxes

    def check_time(self) -> None:
        el = time.perf_counter() - self.t0
        if el > self.budget.max_seconds:
            raise PavingTooLarge(f"the paving exceeded max_seconds={self.budget.max_seconds:g} s "
                                 f"({el:.1f} s, {self.evaluated} boxes evaluated): raise epsilon")
