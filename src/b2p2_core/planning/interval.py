"""Vectorised interval arithmetic with outward rounding (numpy, float64).

An interval batch is a pair ``(lo, hi)`` of float64 arrays of the same shape: one
interval per element, so one call evaluates a whole batch of boxes.

Rounding. Every basic operation (+, -, *, sqrt) is computed in the hardware's
round-to-nearest mode, which IEEE 754 makes correctly rounded (error <= 1/2 ulp, i.e.
<= |x| 2^-53); the lower bound is then moved down and the upper bound up by |x| 2^-50 + 2^-1000
(see :func:`down`), so the exact real result is enclosed (about 4 ulp of widening: cheaper than
``np.nextafter``, which :func:`down_ulp` / :func:`up_ulp` still provide). This needs the process to run in
round-to-nearest: codac (GAOL) switches the whole process to round-upward on import, so it
must never be imported in a process that uses this module (see :func:`assert_round_to_nearest`).

sin and cos. Their extrema over [a, b] are found exactly by locating the critical points
pi/2 + k pi inside [a, b] (a conservative test that may report a critical point that is not
there, which only widens the result); the values at the end points come from numpy's
libm-quality sin/cos, whose error is far below 1e-15 (the tests measure it against 120-bit
mpmath on 4000 arguments up to |x| = 1e4 and require < 2^-51), and are widened by TRIG_ABS_ERR = 2^-48 ~ 3.6e-15 (16 ulp of 1)
before clipping to [-1, 1]. Multiplications by 2 and negations are exact in binary floating
point and need no widening.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Arr = NDArray[np.float64]
IBatch = tuple[Arr, Arr]

TRIG_ABS_ERR = 2.0 ** -48
_NINF = -np.inf
_PINF = np.inf
_TWO_PI = 2.0 * np.pi
_HALF_PI = 0.5 * np.pi
_SLACK = 1e-9  # conservative slack on the critical-point test (in periods)


class RoundingModeError(RuntimeError):
    """The process does not round to nearest (codac was imported?)."""


def assert_round_to_nearest() -> None:
    """Raise :class:`RoundingModeError` unless float64 arithmetic rounds to nearest."""
    one, three = np.float64(1.0), np.float64(3.0)
    if one / three != np.float64(0.3333333333333333) or -one / three != np.float64(-0.3333333333333333):
        raise RoundingModeError(
            "float64 arithmetic is not in round-to-nearest mode (was codac imported in this process?)")


_REL = 2.0 ** -50  # 8 x the unit roundoff 2^-53
_ABS = 2.0 ** -1000  # covers underflow (results below the normal range)


def down(x: Arr) -> Arr:
    """A float below the exact value whose round-to-nearest is x: x - (|x| 2^-50 + 2^-1000).

    For a correctly rounded x, the exact value v satisfies |v - x| <= |x| 2^-53 (normal range)
    or <= 2^-1075 (subnormal); the subtraction, itself rounded, still ends below v (8 x
    margin). Four fast ufunc passes instead of np.nextafter (measured 3-4 x slower here)."""
    return x - (np.abs(x) * _REL + _ABS)


def up(x: Arr) -> Arr:
    """A float above the exact value whose round-to-nearest is x (see :func:`down`)."""
    return x + (np.abs(x) * _REL + _ABS)


def down_ulp(x: Arr) -> Arr:
    """Largest float strictly below x."""
    return np.nextafter(x, _NINF)


def up_ulp(x: Arr) -> Arr:
    """Smallest float strictly above x."""
    return np.nextafter(x, _PINF)


def point(x: Arr) -> IBatch:
    """Degenerate intervals [x, x]."""
    x = np.asarray(x, dtype=float)
    return x, x


def add(a: IBatch, b: IBatch) -> IBatch:
    return down(a[0] + b[0]), up(a[1] + b[1])


def sub(a: IBatch, b: IBatch) -> IBatch:
    return down(a[0] - b[1]), up(a[1] - b[0])


def neg(a: IBatch) -> IBatch:
    return -a[1], -a[0]


def scale_int(a: IBatch, k: int) -> IBatch:
    """k * [a] for k in {-2, -1, 1, 2} (exact: powers of two and sign changes)."""
    if k not in (-2, -1, 1, 2):
        raise ValueError("scale_int only handles exact factors -2, -1, 1, 2")
    lo, hi = a[0] * abs(k), a[1] * abs(k)
    return (lo, hi) if k > 0 else (-hi, -lo)


def mul(a: IBatch, b: IBatch) -> IBatch:
    p1, p2, p3, p4 = a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1]
    lo = np.minimum(np.minimum(p1, p2), np.minimum(p3, p4))
    hi = np.maximum(np.maximum(p1, p2), np.maximum(p3, p4))
    return down(lo), up(hi)


def mul_nonneg(a: IBatch, b: IBatch) -> IBatch:
    """[a] * [b] when both are known to be >= 0."""
    return np.maximum(down(a[0] * b[0]), 0.0), up(a[1] * b[1])


def sqr(a: IBatch) -> IBatch:
    lo2, hi2 = a[0] * a[0], a[1] * a[1]
    straddle = (a[0] <= 0.0) & (a[1] >= 0.0)
    lo = np.where(straddle, 0.0, np.maximum(down(np.minimum(lo2, hi2)), 0.0))
    return lo, up(np.maximum(lo2, hi2))


def sqrt(a: IBatch) -> IBatch:
    """sqrt of [a] ∩ [0, inf) (the negative part, if any, is dropped)."""
    lo = np.maximum(a[0], 0.0)
    hi = np.maximum(a[1], 0.0)
    return np.maximum(down(np.sqrt(lo)), 0.0), up(np.sqrt(hi))


def sum_nonneg(terms: list[IBatch]) -> IBatch:
    """Sum of k intervals with non-negative bounds, rounded once at the end.

    Recursive summation of k non-negative floats has error <= (k - 1) 2^-53 (1 + ...) * sum
    (Higham, gamma_{k-1}); the bounds are widened by k 2^-51 relative, then outward rounded."""
    lo = terms[0][0].copy()
    hi = terms[0][1].copy()
    for t in terms[1:]:
        lo += t[0]
        hi += t[1]
    k = len(terms)
    return np.maximum(down(lo * (1.0 - k * 2.0 ** -51)), 0.0), up(hi * (1.0 + k * 2.0 ** -51))


def div_pos(a: IBatch, b: IBatch) -> IBatch:
    """[a] / [b] for [b] > 0 (rows where b.lo <= 0 give [-inf, inf])."""
    ok = b[0] > 0.0
    bl = np.where(ok, b[0], 1.0)
    bh = np.where(ok, b[1], 1.0)
    q1, q2, q3, q4 = a[0] / bl, a[0] / bh, a[1] / bl, a[1] / bh
    lo = down(np.minimum(np.minimum(q1, q2), np.minimum(q3, q4)))
    hi = up(np.maximum(np.maximum(q1, q2), np.maximum(q3, q4)))
    return np.where(ok, lo, -np.inf), np.where(ok, hi, np.inf)


def _contains_critical(lo: Arr, hi: Arr, offset: float) -> NDArray[np.bool_]:
    """Conservatively: is there k with lo <= offset + 2 k pi <= hi?"""
    k = np.ceil((lo - offset) / _TWO_PI - _SLACK)
    return offset + _TWO_PI * k <= hi + _SLACK * (1.0 + np.abs(hi))


def _periodic(f: Callable[[Arr], Arr], a: IBatch, at_max: float, at_min: float) -> IBatch:
    """Hull of sin or cos (``f``) over [a]: the end values widened by the rounding bound, and
    1 / -1 where [a] holds a point at_max / at_min + 2 k pi (or a whole period)."""
    lo, hi = a
    f1, f2 = f(lo), f(hi)
    rlo = np.minimum(f1, f2) - TRIG_ABS_ERR
    rhi = np.maximum(f1, f2) + TRIG_ABS_ERR
    wide = (hi - lo) >= _TWO_PI
    rhi = np.where(wide | _contains_critical(lo, hi, at_max), 1.0, rhi)
    rlo = np.where(wide | _contains_critical(lo, hi, at_min), -1.0, rlo)
    return np.maximum(rlo, -1.0), np.minimum(rhi, 1.0)


def sin(a: IBatch) -> IBatch:
    return _periodic(np.sin, a, _HALF_PI, -_HALF_PI)


def cos(a: IBatch) -> IBatch:
    return _periodic(np.cos, a, 0.0, np.pi)
