"""The closed loop's no-fly zone check: the Lipschitz shortcut finds exactly what the exact check finds."""

from __future__ import annotations

import numpy as np

from planner.map import CircleZone, Inflated, NoFlyMap, PolygonZone
from sim.loop import _ZoneCheck


def _world() -> NoFlyMap:
    square = PolygonZone(np.array([[200.0, 200.0], [200.0, 300.0], [300.0, 300.0], [300.0, 200.0]]))
    return NoFlyMap(np.array([[-1000.0, -1000.0], [1000.0, 1000.0]]),
                    (square, CircleZone(np.array([-250.0, 100.0]), 60.0)))


def test_zone_check_finds_the_first_entry_of_every_block_as_the_exact_check_does():
    """GIVEN seeded wandering 13 m/s tracks in 50-row blocks, some crossing the square or the
    circle WHEN each block is checked THEN the first row inside equals the exact clearance's
    answer block by block, and the shortcut skipped most blocks far from the zones."""
    world = _world()
    exact = Inflated.build(world, 0.0)
    rng = np.random.default_rng(7)
    skipped = blocks = hits = 0
    for _ in range(20):
        zc = _ZoneCheck()
        pos = rng.uniform(-600.0, 600.0, 2)
        heading = rng.uniform(-np.pi, np.pi)
        for _ in range(30):
            rows = []
            for _ in range(50):
                heading += rng.normal(0.0, 0.05)
                pos = pos + 0.26 * np.array([np.cos(heading), np.sin(heading)])  # 13 m/s x 20 ms
                rows.append((0.0, float(pos[0]), float(pos[1])))
            inside = exact.signed_clearance(np.array([r[1:3] for r in rows])) < 0.0
            want = int(np.argmax(inside)) if inside.any() else None
            ref_before = zc._ref
            got = zc.first_entry(world, None, rows)
            assert got == want
            blocks += 1
            hits += want is not None
            skipped += got is None and ref_before is not None and zc._ref is ref_before
    assert hits > 0  # the tracks do enter zones
    assert skipped > blocks // 2  # and the shortcut is taken far from them
