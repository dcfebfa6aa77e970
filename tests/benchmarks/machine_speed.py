"""How fast this machine's cores are right now (:func:`reference_loop_ms`), printed beside the
figures of a benchmark: on a shared virtual machine the same work costs up to about twice as
much CPU from one minute to the next, so figures of two runs compare only next to this one."""

from __future__ import annotations

import math
import time


def reference_loop_ms() -> float:
    """CPU time (ms, best of 3) of a fixed pure-Python loop; lower is faster."""
    best = math.inf
    for _ in range(3):
        t0 = time.process_time()
        acc = 0
        for i in range(1_000_000):
            acc += i
        best = min(best, time.process_time() - t0)
    return best * 1e3
