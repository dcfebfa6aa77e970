"""Seconds as ROS ``(sec, nanosec)`` pairs (builtin_interfaces Time and Duration), no ROS imports."""

from __future__ import annotations

NS_PER_S = 1_000_000_000


def split_seconds(t: float) -> tuple[int, int]:
    """``t`` s rounded to the nanosecond as (sec, nanosec), 0 <= nanosec < 1e9.

    Rounding the whole value first keeps the pair monotonic in ``t``: rounding only the
    fraction turns 1.999999999999999 s into (1, 0), a second earlier."""
    return divmod(int(round(t * NS_PER_S)), NS_PER_S)
