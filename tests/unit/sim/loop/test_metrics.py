"""sim.loop.metrics.min_clearance_m: the least signed clearance of a track to the zones, exactly
the full evaluation's (the compiled point law at every row), from the rows the Lipschitz bound
cannot rule out; and numpy's clearance (planner.map) within round-off."""

from __future__ import annotations

import math

import numpy as np

from skyscout.planner.kernels import least_clearance
from skyscout.planner.map import CircleZone, Inflated, NoFlyMap, PolygonZone
from skyscout.sim.loop.metrics import min_clearance_m


def _world() -> NoFlyMap:
    square = PolygonZone(np.array([[200.0, 200.0], [200.0, 300.0], [300.0, 300.0], [300.0, 200.0]]))
    tri = PolygonZone(np.array([[500.0, 600.0], [400.0, 800.0], [650.0, 820.0]]))
    return NoFlyMap(np.array([[0.0, 0.0], [1000.0, 1000.0]]), (square, tri, CircleZone(np.array([700.0, 300.0]), 60.0)))


def _every_row(world, track) -> float:
    """The least clearance with no row skipped (a slack no bound exceeds)."""
    zones = Inflated.build(world, 0.0).kernel_zones()
    return float(least_clearance(track[:, 0].copy(), track[:, 1].copy(), math.inf, zones))


def test_min_clearance_is_the_full_minimum_bit_for_bit():
    """GIVEN seeded wandering tracks of 1..9000 rows at 13 m/s-like and faster steps, through,
    along and far from the zones (some with a NaN row) WHEN the least clearance is taken from the
    pruned rows THEN it is that of every row exactly, and numpy's np.min(world.clearance_m(track))
    within 1e-9 m (NaN with a NaN row)."""
    world, rng = _world(), np.random.default_rng(15)
    inside = 0
    for _ in range(200):
        n = int(rng.integers(1, 9000))
        track = rng.normal(0.0, 0.26, (n, 2)).cumsum(axis=0) * rng.choice([1.0, 3.0, 20.0]) + rng.uniform(0, 1000, 2)
        if rng.random() < 0.1:
            track[rng.integers(0, n)] = np.nan
        want = _every_row(world, track)
        got = min_clearance_m(world, track)
        assert got == want or (math.isnan(want) and math.isnan(got)), (n, want, got)
        numpy = float(np.min(world.clearance_m(track)))
        assert abs(got - numpy) <= 1e-9 or (math.isnan(numpy) and math.isnan(got)), (n, numpy, got)
        inside += want < 0.0
    assert inside > 10  # tracks that entered a zone were among them


def test_the_minimum_between_evaluated_rows_is_found():
    """A straight pass whose closest approach to the circle lies between two evaluated rows."""
    world = _world()
    t = np.arange(2000) * 0.26
    track = np.column_stack([t + 300.0, np.full_like(t, 300.0 + 60.0 + 3.7)])  # 3.7 m past the circle's top
    want = _every_row(world, track)
    assert min_clearance_m(world, track) == want and abs(want - 3.7) < 0.01
