"""The shared sin, cos and atan2 (``lf_core::trig``, written for SIMD lanes) against correctly
rounded values from mpmath: within 1 ulp (``SINCOS_MAX_ULP``, ``ATAN2_MAX_ULP``) over random
arguments of every size the reduction handles itself, huge ones (handed to libm's exact
reduction), the hard cases near multiples of pi/2, and the special values, whose bits are
libm's.

Run as a script for more points: ``python python/tests/test_trig.py --points 4000000``."""

from __future__ import annotations

import argparse
import math
import sys

import mpmath
import numpy as np

import leader_follower._native as native

#: The stated bound (crates/lf-core/src/trig.rs).
MAX_ULP = 1.0
mpmath.mp.prec = 160


def arguments(n: int, seed: int) -> np.ndarray:
    """Random arguments: a quarter within a few turns, within headings of long runs, up to
    the reduction's limit 2^20 and beyond; a quarter random bit patterns (any size and sign);
    and the doubles nearest to multiples of pi/2, where the reduction cancels."""
    rng = np.random.default_rng(seed)
    q = n // 5
    parts = [
        rng.uniform(-8.0, 8.0, q),
        rng.uniform(-1e4, 1e4, q),
        rng.uniform(-2.0**21, 2.0**21, q),
        rng.integers(0, 2**64, q, dtype=np.uint64).view(np.float64),
    ]
    k = rng.integers(-(2**20), 2**20, n - 4 * q)
    near = k * (math.pi / 2)
    parts.append(near + rng.integers(-3, 4, len(k)) * np.spacing(near))
    x = np.concatenate(parts)
    return x[np.isfinite(x)]


def ulps(got: float, exact: mpmath.mpf) -> float:
    """|got - exact| in units in the last place of the correctly rounded value."""
    rounded = float(exact)
    unit = math.ulp(rounded) if rounded != 0.0 else math.ulp(0.0)
    return float(abs(mpmath.mpf(got) - exact) / unit)


def worst_sincos(x: np.ndarray) -> tuple[float, float]:
    s, c = native.sincos(x)
    worst, at = 0.0, 0.0
    for xi, si, ci in zip(x.tolist(), s.tolist(), c.tolist()):
        m = mpmath.mpf(xi)
        e = max(ulps(si, mpmath.sin(m)), ulps(ci, mpmath.cos(m)))
        if e > worst:
            worst, at = e, xi
    return worst, at


def worst_atan2(y: np.ndarray, x: np.ndarray) -> tuple[float, tuple[float, float]]:
    got = native.atan2(y, x)
    worst, at = 0.0, (0.0, 0.0)
    for yi, xi, g in zip(y.tolist(), x.tolist(), got.tolist()):
        e = ulps(g, mpmath.atan2(mpmath.mpf(yi), mpmath.mpf(xi)))
        if e > worst:
            worst, at = e, (yi, xi)
    return worst, at


def quotients(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (y, x) of every quadrant, ratios across each of atan's intervals and far beyond."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, n) * 10.0 ** rng.uniform(-8, 8, n)
    ratio = np.where(rng.random(n) < 0.8, rng.uniform(0.0, 3.0, n), 10.0 ** rng.uniform(-30, 30, n))
    y = x * ratio * rng.choice([-1.0, 1.0], n)
    x = np.where(x == 0.0, 1.0, x)
    return y, x


def test_sincos_is_within_one_ulp_of_the_correctly_rounded_values():
    worst, at = worst_sincos(arguments(100_000, 1))
    assert worst <= MAX_ULP, f"{worst:.3f} ulp at x = {at!r}"


def test_atan2_is_within_one_ulp_of_the_correctly_rounded_values():
    worst, at = worst_atan2(*quotients(60_000, 2))
    assert worst <= MAX_ULP, f"{worst:.3f} ulp at (y, x) = {at!r}"


def test_the_special_values_are_libms():
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, -5e-324, 1e-310, 2.0**20, 1e300, -1e300])
    s, c = native.sincos(special)
    for xi, si, ci in zip(special, s, c):
        if math.isfinite(xi):
            assert math.copysign(1.0, si) == math.copysign(1.0, math.sin(xi)), xi  # sin(-0) = -0
            assert ulps(float(si), mpmath.sin(mpmath.mpf(float(xi)))) <= MAX_ULP, xi
            assert ulps(float(ci), mpmath.cos(mpmath.mpf(float(xi)))) <= MAX_ULP, xi
        else:
            assert math.isnan(si) and math.isnan(ci), xi
    ys, xs = np.meshgrid(special, special)
    got = native.atan2(ys.ravel(), xs.ravel())
    for yi, xi, g in zip(ys.ravel(), xs.ravel(), got):
        want = math.atan2(yi, xi)
        assert (math.isnan(g) and math.isnan(want)) or (g == want and math.copysign(1, g) == math.copysign(1, want)), (yi, xi, g, want)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=1_000_000)
    a = parser.parse_args()
    print("sincos: worst %.4f ulp at x = %r" % worst_sincos(arguments(a.points, 11)))
    print("atan2:  worst %.4f ulp at (y, x) = %r" % worst_atan2(*quotients(a.points, 12)))
    sys.exit(0)
