"""One BLAS thread per process unless the environment asks for more (no ROS, no numpy).

NumPy and SciPy load OpenBLAS, which starts a pool of one thread per core when it loads
and has those threads spin while they wait for work. Our linear algebra is small (a
network of a few dozen weights, 2-D hulls, boxes of 4 dimensions): the pool never speeds
anything up, and its start-up spin and wake-ups cost CPU in every node process (about
0.1 CPU-s per process at start-up, 10 % of the robot side's CPU over a climb on the 2-core
machine: README, "What a message costs"). :func:`single_threaded_blas` must run before
numpy is first imported; it leaves a value the user has set alone. Our node packages call it
when they load.

A library caller (a notebook, a benchmark) has usually imported numpy already: the one heavy
BLAS user of the core, the planner's paving, is wrapped in :data:`one_blas_thread`, which
limits the loaded BLAS at run time (threadpoolctl) for the duration of the call. Its
(envelopes x constraints) @ (constraints x boxes) products gain nothing from a second thread:
2-stage paving, 8.2 CPU-s for 4.9 s of wall time on the pool, 4.0 CPU-s for 3.9 s on one thread.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from typing import ParamSpec, TypeVar

from threadpoolctl import threadpool_limits

BLAS_THREADS_VARIABLE = "OPENBLAS_NUM_THREADS"

_P = ParamSpec("_P")
_R = TypeVar("_R")


def one_blas_thread(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    """Decorator: each call of ``fn`` runs with the process's BLAS limited to one thread (the
    limit taken and restored around the call, which any threadpoolctl >= 3.0 does right)."""

    @functools.wraps(fn)
    def run(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return run


def single_threaded_blas() -> None:
    """Set ``OPENBLAS_NUM_THREADS=1`` for this process (and its children) unless it is set."""
    os.environ.setdefault(BLAS_THREADS_VARIABLE, "1")
