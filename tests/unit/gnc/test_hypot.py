"""guidance.hypot, the laws' sqrt(x^2 + y^2): the same bits compiled and uncompiled, the correctly
rounded root (exact integer arithmetic is the oracle) wherever it is a normal float and within one
ulp below that, and CPython's math.hypot bit for bit on the interpreters whose algorithm it states
(3.12 on), on seeded inputs across the whole float range: exact ties and subnormals included."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from skyscout.gnc import guidance, jit

EDGES = [(0.0, 0.0), (-0.0, 0.0), (0.0, -2.5), (3.0, 4.0), (-3.0, -4.0), (1.0, 0.0), (math.inf, math.nan),
         (math.nan, -math.inf), (math.nan, 1.0), (1.0, math.nan), (1e308, 1e308), (1.7976931348623157e308, 1.0),
         (5e-324, 5e-324), (1e-320, 3e-321), (2.2250738585072014e-308, 1e-310), (1.0, 1e-200), (1e-310, 1.0),
         (0.1, 0.2), (13.0, 13.000000000000002), (94.7124637585821, 86.19369865419321),
         (7.1526140646918e-310, 5.36159691203917e-309)]


def _inputs(n: int, seed: int) -> list[tuple[float, float]]:
    """EDGES, then n pairs each: flight-sized normals; random sign, mantissa and exponent over the
    whole range; pairs within 2**40 of each other's size; Pythagorean triples scaled by a power of
    two (exact squares whose sum's root may be a tie); the larger below 2**-1022 (subnormal)."""
    rng = np.random.default_rng(seed)
    out = list(EDGES)
    out += [tuple(p) for p in (rng.standard_normal((n, 2)) * 100.0).tolist()]
    out += [tuple(p) for p in np.ldexp(rng.uniform(-1.0, 1.0, (n, 2)), rng.integers(-1074, 1024, (n, 2))).tolist()]
    e = rng.integers(-60, 60, n)
    near = np.ldexp(-rng.random(n), e + rng.integers(-40, 40, n))
    out += list(zip(np.ldexp(rng.random(n), e).tolist(), near.tolist()))
    m, k = rng.integers(2, 2**13, n), rng.integers(1, 2**12, n)
    a, b = (m * m - k * k).astype(float), (2 * m * k).astype(float)  # a^2 + b^2 = (m^2 + k^2)^2
    s = rng.integers(-80, 60, n)
    out += list(zip(np.ldexp(a + rng.integers(0, 2, n), s).tolist(), np.ldexp(b, s).tolist()))
    out += [tuple(p) for p in np.ldexp(rng.uniform(-1.0, 1.0, (n, 2)), rng.integers(-1074, -1021, (n, 2))).tolist()]
    return out


def exact_hypot(x: float, y: float) -> float:
    """sqrt(x^2 + y^2) correctly rounded (to nearest, ties to even), by integer arithmetic."""
    if math.isinf(x) or math.isinf(y):
        return math.inf
    if math.isnan(x) or math.isnan(y):
        return math.nan
    (nx, dx), (ny, dy) = abs(x).as_integer_ratio(), abs(y).as_integer_ratio()
    p = max(dx.bit_length(), dy.bit_length()) - 1  # both denominators are powers of two: 2**p clears them
    num = (nx << (p - dx.bit_length() + 1)) ** 2 + (ny << (p - dy.bit_length() + 1)) ** 2  # (x^2 + y^2) 4**p
    if num == 0:
        return 0.0
    t = 64 + max(0, 60 - num.bit_length() // 2)  # bits beyond the root's leading 53: the sticky bit decides
    r = math.isqrt(num << (2 * t))
    r = 2 * r + (r * r != num << (2 * t))  # an inexact root is just above its floor: never a false tie
    try:
        return r / (1 << (p + t + 1))  # int / int is correctly rounded, into the subnormals too
    except OverflowError:
        return math.inf


def _same(a: float, b: float) -> bool:
    return (a == b and math.copysign(1.0, a) == math.copysign(1.0, b)) or (a != a and b != b)


def _ulps(a: float, b: float) -> float:
    return 0.0 if _same(a, b) else abs(a - b) / math.ulp(b)


def test_the_exact_oracle_is_exact():
    """The oracle on cases whose root is known: Pythagorean triples, a tie at half an ulp, below
    the subnormal range, and overflow."""
    assert exact_hypot(3.0, 4.0) == 5.0 and exact_hypot(-5e-324, 0.0) == 5e-324
    assert exact_hypot(1e308, 1e308) == 1e308 * math.sqrt(2.0)  # sqrt(2) rounds once either way here
    assert exact_hypot(1.7976931348623157e308, 1.7976931348623157e308) == math.inf
    assert exact_hypot(1.0, 2.0**-27) == 1.0  # 1 + 2**-55: below half an ulp of 1
    assert exact_hypot(1.0, 2.0**-26) == 1.0  # 1 + 2**-53 - ...: just below the tie, rounds down
    assert exact_hypot(1.0, 2.0**-26 * (1 + 2.0**-20)) == 1.0 + 2.0**-52  # just above it, rounds up


def test_hypot_compiled_is_hypot_uncompiled():
    """GIVEN 120,000 seeded pairs and the edges WHEN guidance.hypot runs as plain Python and
    compiled (the laws' namespace) THEN both give the same bits."""
    if not jit.AVAILABLE:
        pytest.skip("numba not installed")
    law = guidance.LAWS.hypot
    assert [(x, y) for x, y in _inputs(20_000, seed=6) if not _same(law(x, y), guidance.hypot(x, y))] == []


def test_hypot_is_the_correctly_rounded_root_but_for_subnormal_results():
    """GIVEN 60,000 seeded pairs and the edges WHEN guidance.hypot runs (as plain Python: the law
    the compiled one equals) THEN it is the correctly rounded root wherever that is a normal float
    (exact ties of the Pythagorean pairs included), and within one ulp of it where it is subnormal
    (the scaling back rounds a second time there: 68 of these inputs, as in CPython 3.12)."""
    inputs = _inputs(10_000, seed=5)
    misses = [(x, y) for x, y in inputs if not _same(guidance.hypot(x, y), exact_hypot(x, y))]
    assert all(exact_hypot(x, y) < sys.float_info.min for x, y in misses), misses[:3]
    assert max(_ulps(guidance.hypot(x, y), exact_hypot(x, y)) for x, y in misses) <= 1.0
    assert 0 < len(misses) < 200  # the subnormal pairs do reach that rounding


@pytest.mark.skipif(sys.version_info < (3, 12), reason="CPython 3.10-3.11 compute math.hypot by an older algorithm")
def test_hypot_is_cpythons_from_3_12():
    """On CPython 3.12 and later, guidance.hypot is math.hypot bit for bit on the same inputs."""
    assert [(x, y) for x, y in _inputs(10_000, seed=7) if not _same(guidance.hypot(x, y), math.hypot(x, y))] == []


def test_the_comparison_sees_a_last_bit_difference():
    """The exact oracle tells apart formulas that differ in the last bit: sqrt(x*x + y*y) misses
    the correctly rounded root on hundreds of flight-size pairs where guidance.hypot misses none."""
    inputs = _inputs(2_000, seed=8)[len(EDGES):2_000 + len(EDGES)]
    assert len([1 for x, y in inputs if not _same(math.sqrt(x * x + y * y), exact_hypot(x, y))]) > 100
    assert [1 for x, y in inputs if not _same(guidance.hypot(x, y), exact_hypot(x, y))] == []
