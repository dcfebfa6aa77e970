"""One BLAS thread per process unless the environment asks for more (no ROS, no numpy).

NumPy and SciPy load OpenBLAS, which starts a pool of one thread per core when it loads
and has those threads spin while they wait for work. Our linear algebra is small (a
network of a few dozen weights, 2-D hulls, boxes of 4 dimensions): the pool never speeds
anything up, and its start-up spin and wake-ups cost CPU in every node process (about
0.1 CPU-s per process at start-up, 10 % of the robot side's CPU over a climb on the 2-core
machine: README, "What a message costs"). :func:`single_threaded_blas` must run before
numpy is first imported; it leaves a value the user has set alone.
"""

from __future__ import annotations

import os

BLAS_THREADS_VARIABLE = "OPENBLAS_NUM_THREADS"


def single_threaded_blas() -> None:
    """Set ``OPENBLAS_NUM_THREADS=1`` for this process (and its children) unless it is set."""
    os.environ.setdefault(BLAS_THREADS_VARIABLE, "1")
