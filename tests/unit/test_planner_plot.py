"""The plan picture is written for both planners, including a failed plan."""

import math

import numpy as np

from planner.astar import plan
from planner.map import CircleZone, NoFlyMap, PolygonZone
from planner.path import PlannerParams, Pose2D
from planner.standard import plan_standard
from sim.plan_plot import draw_plan


def test_draw_plan_writes_a_png(tmp_path):
    world = NoFlyMap(np.array([[0.0, 0.0], [1000.0, 1000.0]]), (PolygonZone(np.array([[300.0, 200.0], [300.0, 400.0], [500.0, 400.0], [500.0, 200.0]])), CircleZone(np.array([700.0, 600.0]), 80.0)))
    p = PlannerParams()
    start, goal = Pose2D(np.array([100.0, 100.0]), 0.0), np.array([900.0, 900.0])
    r = plan(world, start, goal, math.pi / 2, p)
    s = plan_standard(world, start, goal, p)
    out = tmp_path / "plan.png"
    draw_plan(out, world, p, r, s, title="map")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    bad = plan(world, Pose2D(np.array([400.0, 300.0]), 0.0), goal, None, p)
    draw_plan(tmp_path / "bad.png", world, p, bad)
    assert (tmp_path / "bad.png").stat().st_size > 10_000
    # the CLI draws a standard-only plan with result=None
    draw_plan(tmp_path / "std.png", world, p, None, standard=s, title="standard")
    assert (tmp_path / "std.png").stat().st_size > 10_000
