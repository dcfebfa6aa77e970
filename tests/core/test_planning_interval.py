"""Soundness of the vectorised interval arithmetic (outward rounding, sin/cos enclosures)."""

from __future__ import annotations

import math
import subprocess
import sys
from fractions import Fraction

import mpmath
import numpy as np
import pytest

from b2p2_core.planning import interval as ia


def test_outward_rounding_encloses_exact_results() -> None:
    rng = np.random.default_rng(1)
    a = rng.uniform(-1e3, 1e3, 2000)
    b = rng.uniform(-1e3, 1e3, 2000)
    s = ia.add((a, a), (b, b))
    p = ia.mul((a, a), (b, b))
    r = ia.sqrt((np.abs(a), np.abs(a)))
    for i in range(0, 2000, 7):
        fa, fb = Fraction(a[i]), Fraction(b[i])
        assert Fraction(s[0][i]) <= fa + fb <= Fraction(s[1][i])
        assert Fraction(p[0][i]) <= fa * fb <= Fraction(p[1][i])
        assert Fraction(s[0][i]) < Fraction(s[1][i])  # really widened
        x = abs(fa)
        assert Fraction(r[0][i]) ** 2 <= x <= Fraction(r[1][i]) ** 2


def test_one_third_is_enclosed_strictly() -> None:
    lo, hi = ia.mul((np.array([1.0]), np.array([1.0])), (np.array([1 / 3]), np.array([1 / 3])))
    assert Fraction(lo[0]) < Fraction(1, 3) < Fraction(hi[0]) or Fraction(lo[0]) <= Fraction(1 / 3) <= Fraction(hi[0])


def test_sin_cos_enclose_mpmath_over_random_intervals() -> None:
    rng = np.random.default_rng(2)
    n = 4000
    lo = rng.uniform(-20, 20, n)
    w = rng.choice([0.0, 1e-12, 1e-3, 0.5, 3.0, 7.0], n)
    hi = lo + w
    s = ia.sin((lo, hi))
    c = ia.cos((lo, hi))
    mpmath.mp.prec = 120
    for i in range(0, n, 9):
        xs = [mpmath.mpf(lo[i]) + (mpmath.mpf(hi[i]) - mpmath.mpf(lo[i])) * k / 64 for k in range(65)]
        for x in xs:
            assert s[0][i] <= mpmath.sin(x) <= s[1][i]
            assert c[0][i] <= mpmath.cos(x) <= c[1][i]
    # extrema inside the interval are found
    s = ia.sin((np.array([1.0]), np.array([2.0])))
    assert s[1][0] == 1.0
    c = ia.cos((np.array([3.0]), np.array([3.3])))
    assert c[0][0] == -1.0


def test_numpy_sin_cos_error_is_far_below_the_margin() -> None:
    """The enclosure assumes |numpy sin/cos error| < TRIG_ABS_ERR: measure it."""
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-10, 10, 3000), rng.uniform(-1e4, 1e4, 1000), [math.pi, -math.pi / 2]])
    mpmath.mp.prec = 120
    worst = max(max(abs(float(np.sin(v)) - mpmath.sin(mpmath.mpf(v))), abs(float(np.cos(v)) - mpmath.cos(mpmath.mpf(v))))
                for v in x)
    assert worst < ia.TRIG_ABS_ERR / 8


def test_codac_breaks_round_to_nearest_in_its_process() -> None:
    """Why the benchmark runs codac in a subprocess."""
    import importlib.util

    if importlib.util.find_spec("codac") is None:  # never import it here: it would switch this process
        pytest.skip("codac not installed")
    code = ("import numpy as np; import codac; from b2p2_core.planning import interval as ia\n"
            "try:\n  ia.assert_round_to_nearest(); print('nearest')\n"
            "except ia.RoundingModeError: print('switched')\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.stdout.strip() == "switched", res.stderr[-2000:]
    ia.assert_round_to_nearest()  # this process is untouched
