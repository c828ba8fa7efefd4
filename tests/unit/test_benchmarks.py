"""benchmarks/planner.py's harder family (issue 19): the maps it draws are what its table says they
are. Frame (north, east) [m]."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from skyscout.planner.map import CircleZone, PolygonZone
from skyscout.planner.path import PlannerParams

PARAMS = PlannerParams(max_expansions=10_000)


@pytest.fixture(scope="module")
def bench():
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "planner.py"
    spec = importlib.util.spec_from_file_location("benchmark_planner", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_hard_maps_are_valid_and_mixed_as_stated(bench):
    """Every map is a valid map (zones may cross the edge), start and goal at least margin + R from
    every zone; a third are corridor maps, half have a goal heading, in both halves alike."""
    kinds, headed = {0: [], 1: []}, {0: [], 1: []}
    for seed in range(36):
        world, start, goal, gh, kind = bench.hard_case(seed, PARAMS)
        assert world.problems() == []
        clear = world.clearance_m(np.array([start.pos_ne_m, goal]))
        assert clear.min() >= PARAMS.margin_m + PARAMS.min_turn_radius_m
        assert -math.pi <= start.heading_rad <= math.pi
        kinds[seed % 2].append(kind == "corridor")
        headed[seed % 2].append(gh is not None)
    for half in (0, 1):
        assert sum(kinds[half]) == 6 and sum(headed[half]) == 9  # 18 maps a half: a third, a half


def test_corridor_walls_cross_the_map_with_one_gap_of_1_to_3_turn_radii(bench):
    """A corridor map's walls run past the map edge on both sides and leave one opening, 1-3 R
    wide, inside the map, with start and goal on either side of each wall."""
    for seed in range(0, 60, 3):
        world, start, goal, gh, kind = bench.hard_case(seed, PARAMS)
        assert kind == "corridor"
        walls = [z for z in world.zones if isinstance(z, PolygonZone)]
        assert len(walls) in (2, 4) and all(isinstance(z, CircleZone) for z in world.zones if z not in walls)
        ext = world.extent_ne_m
        for a, b in zip(walls[0::2], walls[1::2]):
            for w in (a, b):  # each piece starts beyond the edge
                assert not world.inside_extent(w.vertices_ne_m).all()
            gap = np.linalg.norm(0.5 * (a.vertices_ne_m[1] + a.vertices_ne_m[2])
                                 - 0.5 * (b.vertices_ne_m[0] + b.vertices_ne_m[3]))
            assert PARAMS.min_turn_radius_m - 1e-6 <= gap <= 3.0 * PARAMS.min_turn_radius_m + 1e-6
            mid = 0.25 * (a.vertices_ne_m[1] + a.vertices_ne_m[2] + b.vertices_ne_m[0] + b.vertices_ne_m[3])
            assert np.all(mid >= ext[0]) and np.all(mid <= ext[1])  # the opening is inside the map
            u = a.vertices_ne_m[1] - a.vertices_ne_m[0]
            side = [np.sign(u[0] * (p[1] - a.vertices_ne_m[0, 1]) - u[1] * (p[0] - a.vertices_ne_m[0, 0]))
                    for p in (start.pos_ne_m, goal)]
            assert side[0] != side[1]


def test_hard_maps_are_seeded(bench):
    """The same seed draws the same map, start and goal."""
    for seed in (0, 1, 5):
        a, b = bench.hard_case(seed, PARAMS), bench.hard_case(seed, PARAMS)
        assert len(a[0].zones) == len(b[0].zones)
        np.testing.assert_array_equal(a[1].pos_ne_m, b[1].pos_ne_m)
        assert a[1].heading_rad == b[1].heading_rad and a[3] == b[3]
