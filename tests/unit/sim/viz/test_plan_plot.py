"""The plan picture is written for both planners, including a failed plan, and draws what the
plans hold: the zones (filled, east right and north up), the margin outline, the paths."""

import math
import os
import stat

import numpy as np
import pytest
from matplotlib.figure import Figure

from skyscout.planner.astar import plan
from skyscout.planner.map import CircleZone, NoFlyMap, PolygonZone
from skyscout.planner.path import PlannerParams, Pose2D, sample_path
from skyscout.planner.standard import plan_standard
from skyscout.sim.viz.plan_plot import _zone_outline, draw_plan


@pytest.fixture
def saved_figures(monkeypatch):
    """The Figures draw_plan saves, in order (savefig still writes the PNG)."""
    figs = []
    real = Figure.savefig

    def savefig(fig, *a, **kw):
        figs.append(fig)
        return real(fig, *a, **kw)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return figs


def _xy(line) -> np.ndarray:
    """A line's points as (N, 2) (north, east): the plot's y is north, its x east."""
    return np.column_stack([np.asarray(line.get_ydata(), dtype=float), np.asarray(line.get_xdata(), dtype=float)])


def _labelled(ax, prefix: str) -> list:
    return [ln for ln in ax.lines if ln.get_label().startswith(prefix)]


def _check_zones(ax, world, margin_m):
    """One filled patch per zone, on the zone's outline; one dashed outline per zone, margin_m
    from that zone all round (the inflated boundary the planner keeps off)."""
    fills = ax.patches
    assert len(fills) == len(world.zones)
    for patch, z in zip(fills, world.zones):
        np.testing.assert_allclose(patch.get_xy()[:, ::-1][: len(_zone_outline(z))], _zone_outline(z), atol=1e-9)
    dashed = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
    assert len(dashed) == len(world.zones)
    for ln, z in zip(dashed, world.zones):
        d = NoFlyMap(world.extent_ne_m, (z,)).clearance_m(_xy(ln))
        np.testing.assert_allclose(d, margin_m, atol=1e-6)  # 1 um: outline arithmetic


def test_draw_plan_writes_a_png(tmp_path, saved_figures):
    world = NoFlyMap(np.array([[0.0, 0.0], [1000.0, 1000.0]]),
                     (PolygonZone(np.array([[300.0, 200.0], [300.0, 400.0], [500.0, 400.0], [500.0, 200.0]])),
                      CircleZone(np.array([700.0, 600.0]), 80.0)))
    p = PlannerParams()
    start, goal = Pose2D(np.array([100.0, 100.0]), 0.0), np.array([900.0, 900.0])
    r = plan(world, start, goal, math.pi / 2, p)
    s = plan_standard(world, start, goal, p)
    assert r.status == "ok" and s.status == "ok" and s.unflyable  # the picture has all of them to draw
    out = tmp_path / "plan.png"
    draw_plan(out, world, p, r, s, title="map")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    ax = saved_figures[-1].axes[0]
    _check_zones(ax, world, p.margin_m)
    # the modified path is the sampled plan, from the start pose to the goal
    (mod,) = _labelled(ax, "modified A*")
    np.testing.assert_array_equal(_xy(mod), sample_path(r.segments, 1.0)[0])
    np.testing.assert_allclose(_xy(mod)[[0, -1]], [start.pos_ne_m, goal], atol=1e-6)
    (wps,) = _labelled(ax, "waypoints")
    np.testing.assert_array_equal(_xy(wps), [w.pos_ne_m for w in r.waypoints])
    (ctr,) = _labelled(ax, "arc centres")
    np.testing.assert_array_equal(_xy(ctr), [sg.center_ne_m for sg in r.segments if sg.kind == "arc"])
    # the standard path through its cell corners, with a cross on every corner it cannot fly
    (std,) = _labelled(ax, "standard A*")
    np.testing.assert_array_equal(_xy(std), [s.segments[0].start_ne_m] + [sg.end_ne_m for sg in s.segments])
    crosses = [ln for ln in ax.lines if ln.get_marker() == "x"]
    assert len(crosses) == len(s.unflyable)
    np.testing.assert_array_equal(np.vstack([_xy(ln) for ln in crosses]), [pos for _, pos, _ in s.unflyable])

    bad = plan(world, Pose2D(np.array([400.0, 300.0]), 0.0), goal, None, p)
    assert bad.status != "ok"
    draw_plan(tmp_path / "bad.png", world, p, bad)
    assert (tmp_path / "bad.png").stat().st_size > 10_000
    ax = saved_figures[-1].axes[0]
    _check_zones(ax, world, p.margin_m)
    assert not _labelled(ax, "modified A*") and not _labelled(ax, "standard A*")
    assert f"({bad.status}: {bad.reason})" in ax.get_title()  # the failure is named on the picture

    # the CLI draws a standard-only plan with result=None
    draw_plan(tmp_path / "std.png", world, p, None, standard=s, title="standard")
    assert (tmp_path / "std.png").stat().st_size > 10_000
    ax = saved_figures[-1].axes[0]
    _check_zones(ax, world, p.margin_m)
    assert not _labelled(ax, "modified A*")
    (std,) = _labelled(ax, "standard A*")
    np.testing.assert_array_equal(_xy(std), [s.segments[0].start_ne_m] + [sg.end_ne_m for sg in s.segments])
    (st,), (gl,) = _labelled(ax, "start"), _labelled(ax, "goal")
    np.testing.assert_array_equal(_xy(st)[0], s.segments[0].start_ne_m)
    np.testing.assert_array_equal(_xy(gl)[0], s.segments[-1].end_ne_m)
    assert len(saved_figures) == 3


def test_the_plan_picture_is_written_atomically_with_the_umask_mode(tmp_path, monkeypatch):
    """`plan --png`: a failure half way through the picture (a kill, a full disk) leaves the old
    picture whole, with no temporary file; a new picture has the mode open() gives (umask)."""
    world = NoFlyMap(np.array([[0.0, 0.0], [500.0, 500.0]]), (CircleZone(np.array([250.0, 250.0]), 50.0),))
    out = tmp_path / "plan.png"
    old_umask = os.umask(0o077)
    try:
        draw_plan(out, world, PlannerParams(), None)
        assert stat.S_IMODE(out.stat().st_mode) == 0o600
        os.umask(0o022)
        out.unlink()
        draw_plan(out, world, PlannerParams(), None)
        assert stat.S_IMODE(out.stat().st_mode) == 0o644
    finally:
        os.umask(old_umask)
    before = out.read_bytes()
    real = Figure.savefig

    def dies_half_way(fig, fh, *a, **kw):
        real(fig, fh, *a, **kw)
        fh.truncate(10)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", dies_half_way)
    with pytest.raises(OSError):
        draw_plan(out, world, PlannerParams(), None)
    assert out.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["plan.png"]
