"""Seconds to ROS (sec, nanosec) pairs: rounded as a whole, never a second early."""

from __future__ import annotations

import numpy as np

from b2p2_core.rostime import split_seconds


def test_split_seconds_rounds_the_whole_value():
    assert split_seconds(1.999999999999999) == (2, 0)        # the fraction alone rounds to 1e9
    assert split_seconds(0.0) == (0, 0)
    assert split_seconds(2.5) == (2, 500_000_000)
    assert split_seconds(1.0000000004) == (1, 0) and split_seconds(1.0000000006) == (1, 1)


def test_split_seconds_is_monotonic_over_accumulated_steps():
    """Times accumulated in steps of 1/240 s (as a simulator would) give pairs that never go back."""
    t = np.cumsum(np.full(240 * 60, 1.0 / 240.0))
    pairs = [split_seconds(float(x)) for x in t]
    assert all(b >= a for a, b in zip(pairs, pairs[1:]))
    assert all(0 <= ns < 1_000_000_000 for _s, ns in pairs)
