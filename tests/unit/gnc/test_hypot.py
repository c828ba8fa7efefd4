"""guidance.hypot, the laws' sqrt(x^2 + y^2): CPython's math.hypot (the outside oracle) bit for
bit, compiled and uncompiled, on seeded inputs across the whole float range."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyscout.gnc import guidance, jit

EDGES = [(0.0, 0.0), (-0.0, 0.0), (0.0, -2.5), (3.0, 4.0), (-3.0, -4.0), (1.0, 0.0), (math.inf, math.nan),
         (math.nan, -math.inf), (math.nan, 1.0), (1.0, math.nan), (1e308, 1e308), (1.7976931348623157e308, 1.0),
         (5e-324, 5e-324), (1e-320, 3e-321), (2.2250738585072014e-308, 1e-310), (1.0, 1e-200), (1e-310, 1.0),
         (0.1, 0.2), (13.0, 13.000000000000002)]


def _inputs(n: int, seed: int) -> list[tuple[float, float]]:
    """EDGES, then n normal pairs of flight size, n pairs of random sign, mantissa and exponent
    over the whole range (subnormals included), and n pairs within 2**40 of each other's size."""
    rng = np.random.default_rng(seed)
    out = list(EDGES)
    out += [tuple(p) for p in (rng.standard_normal((n, 2)) * 100.0).tolist()]
    out += [tuple(p) for p in np.ldexp(rng.uniform(-1.0, 1.0, (n, 2)), rng.integers(-1074, 1024, (n, 2))).tolist()]
    e = rng.integers(-60, 60, n)
    near = np.ldexp(-rng.random(n), e + rng.integers(-40, 40, n))
    out += list(zip(np.ldexp(rng.random(n), e).tolist(), near.tolist()))
    return out


def _same(a: float, b: float) -> bool:
    return (a == b and math.copysign(1.0, a) == math.copysign(1.0, b)) or (a != a and b != b)


def _misses(fn, inputs) -> list:
    return [(x, y, fn(x, y), math.hypot(x, y)) for x, y in inputs if not _same(fn(x, y), math.hypot(x, y))]


def test_hypot_is_cpythons_uncompiled():
    """GIVEN 60,000 seeded pairs and the edges (zeros, infinities beating NaN, subnormals, the
    largest floats) WHEN guidance.hypot runs as plain Python THEN it is math.hypot bit for bit."""
    assert _misses(guidance.hypot, _inputs(20_000, seed=5)) == []


@pytest.mark.skipif(not jit.AVAILABLE, reason="numba not installed")
def test_hypot_is_cpythons_compiled():
    """GIVEN 600,000 seeded pairs and the edges WHEN guidance.hypot runs compiled (the laws'
    namespace) THEN it is math.hypot bit for bit: the compiled laws need nothing from CPython."""
    assert _misses(guidance.LAWS.hypot, _inputs(200_000, seed=6)) == []


def test_the_comparison_sees_a_last_bit_difference():
    """The corpus tells apart formulas that differ in the last bit: sqrt(x*x + y*y) (what a
    compiled law would use without this one) misses math.hypot on thousands of the flight-size
    pairs, and the reference's own one-ulp neighbour misses it everywhere."""
    inputs = _inputs(2_000, seed=7)[len(EDGES):2_000 + len(EDGES)]
    assert len(_misses(lambda x, y: math.sqrt(x * x + y * y), inputs)) > 100
    assert len(_misses(lambda x, y: math.nextafter(math.hypot(x, y), math.inf), inputs)) == len(inputs)
