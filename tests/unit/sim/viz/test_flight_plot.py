"""The flight picture (`fly --png`): the track over the plan picture's map with the plan, the
standard A* path, start, goal and the wind, and the thesis's time histories, each drawing exactly
the trajectory's columns; missions without a plan (1-3) and a flight that never left draw too."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.figure import Figure

from skyscout.planner.path import sample_path
from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.core.resources import find_input
from skyscout.sim.core.trajectory import Trajectory
from skyscout.sim.flight.fly import draw_flight_result, fly_scenario
from skyscout.sim.viz.flight_plot import PANELS, THROTTLE_LABEL, draw_flight
from skyscout.sim.viz.recording import RecordingScene

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
YLABELS = ["bank angle [deg]", "altitude [m]", "airspeed [m/s]", "cross-track error [m]", "surface deflection [deg]"]


@pytest.fixture
def saved_figures(monkeypatch):
    """The Figures saved, in order (savefig still writes the file)."""
    figs = []
    real = Figure.savefig

    def savefig(fig, *a, **kw):
        figs.append(fig)
        return real(fig, *a, **kw)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return figs


def _flight(name: str, **overrides):
    sc = load_scenario(find_input(name, "scenario")).with_overrides({"plant": "linear", **overrides})
    return fly_scenario(sc)


def _labelled(ax, label: str) -> list:
    return [ln for ln in ax.get_lines() if ln.get_label() == label]


def _xy_ne(line) -> np.ndarray:
    return np.column_stack([np.asarray(line.get_ydata(), float), np.asarray(line.get_xdata(), float)])


def _split(fig):
    """(map axes, the five time panels top to bottom, the throttle twin)."""
    axes = fig.axes
    assert len(axes) == 1 + len(PANELS) + 1
    return axes[0], axes[1:1 + len(PANELS)], axes[-1]


def _check_time_histories(panels, twin, traj: Trajectory):
    assert [ax.get_ylabel() for ax in panels] == YLABELS  # quantities in words, with units
    assert panels[-1].get_xlabel() == "time [s]"
    deg = 180.0 / math.pi
    expect = {0: {"command": deg * traj["roll_cmd_rad"], "response": deg * traj["roll_rad"]},
              1: {"target": traj["alt_cmd_m"], "flown": traj["alt_m"]},
              2: {"command": traj["airspeed_cmd_mps"], "true airspeed": traj["airspeed_mps"]},
              3: {"guidance's (+ right of the path)": traj["xte_m"]},
              4: {"aileron": deg * traj["aileron_rad"], "elevator": deg * traj["elevator_rad"],
                  "rudder": deg * traj["rudder_rad"]}}
    for k, series in expect.items():
        lines = {ln.get_label(): ln for ln in panels[k].get_lines()}
        assert set(lines) == set(series), k
        for label, values in series.items():
            np.testing.assert_array_equal(lines[label].get_xdata(), traj["t_s"])
            np.testing.assert_allclose(lines[label].get_ydata(), values, rtol=1e-15, err_msg=label)
    assert twin.get_ylabel() == THROTTLE_LABEL
    np.testing.assert_allclose(twin.get_lines()[0].get_ydata(), 100.0 * traj["throttle_norm"], rtol=1e-15)
    legend = [t.get_text() for t in panels[-1].get_legend().get_texts()]
    assert legend == ["aileron", "elevator", "rudder", "throttle"]


def test_a_planned_flight_in_wind_draws_map_plan_wind_and_time_histories(tmp_path, saved_figures):
    # GIVEN map I flown for 30 s in a 5 m/s wind from the west
    r = _flight("map1-heading0", duration_s=30, wind={"speed_mps": 5.0, "from_deg": 270.0})
    out = tmp_path / "flight.png"
    # WHEN drawn THEN a PNG
    draw_flight_result(out, r)
    assert out.read_bytes()[:8] == PNG_MAGIC and out.stat().st_size > 50_000
    ax, panels, twin = _split(saved_figures[-1])
    # the map: the zones raw (filled) and inflated (dashed), as the plan picture draws them
    world = r.scenario.world()
    assert len(ax.patches) == len(world.zones)
    assert len([ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]) == len(world.zones)
    (track,) = _labelled(ax, "flown track")
    np.testing.assert_array_equal(_xy_ne(track), r.trajectory.pos_ne_m())
    (plan,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("modified A*")]
    np.testing.assert_array_equal(_xy_ne(plan), sample_path(r.plan.segments, 1.0)[0])
    (std,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("standard A*")]
    assert len(std.get_xdata()) >= 2
    (start,), (goal,) = _labelled(ax, "start"), _labelled(ax, "goal")
    np.testing.assert_allclose(_xy_ne(start)[0], r.scenario.spec.start.pos_ne_m, atol=1e-9)
    np.testing.assert_allclose(_xy_ne(goal)[0], r.scenario.spec.goal.pos_ne_m, atol=1e-6)
    assert ax.get_xlabel() == "east [m]" and ax.get_ylabel() == "north [m]"
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"no-fly zone", "flown track", "start", "goal"} <= set(legend)
    # the wind arrow points where the wind blows to: east (the map's +x), tail to head
    (wind,) = [c for c in ax.texts if c.get_gid() == "wind"]
    tail_to_head = -np.asarray(wind.xyann, dtype=float)
    np.testing.assert_allclose(tail_to_head / np.linalg.norm(tail_to_head), [1.0, 0.0], atol=1e-12)
    assert any(t.get_text() == "wind 5.0 m/s\nfrom 270 deg" for t in ax.texts)
    _check_time_histories(panels, twin, r.trajectory)


@pytest.mark.parametrize("name", ["mission1-bank-hold", "mission2-line-heading90", "mission3-loiter-r100"])
def test_missions_without_a_plan_draw_the_track_and_start(tmp_path, saved_figures, name):
    r = _flight(name, duration_s=10)
    assert r.plan is None
    draw_flight_result(tmp_path / "f.png", r)
    assert (tmp_path / "f.png").read_bytes()[:8] == PNG_MAGIC
    ax, panels, twin = _split(saved_figures[-1])
    np.testing.assert_array_equal(_xy_ne(_labelled(ax, "flown track")[0]), r.trajectory.pos_ne_m())
    (start,) = _labelled(ax, "start")
    np.testing.assert_allclose(_xy_ne(start)[0], r.scenario.spec.start.pos_ne_m)
    assert not [ln for ln in ax.get_lines() if "A*" in ln.get_label()] and not _labelled(ax, "goal")
    assert not [c for c in ax.texts if c.get_gid() == "wind"]  # calm air: no arrow
    # the view holds the whole track (the 4 km map extent would shrink a 100 m circle to a dot)
    pos = r.trajectory.pos_ne_m()
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 < pos[:, 1].min() and pos[:, 1].max() < x1 and y0 < pos[:, 0].min() and pos[:, 0].max() < y1
    assert x1 - x0 < 1000.0
    _check_time_histories(panels, twin, r.trajectory)


def test_a_flight_that_never_left_still_draws(tmp_path, saved_figures):
    sc = load_scenario(find_input("map1-heading0", "scenario"))
    draw_flight(tmp_path / "f.png", Trajectory.from_rows([]), RecordingScene.of(sc), title="no path")
    assert (tmp_path / "f.png").read_bytes()[:8] == PNG_MAGIC
    ax, panels, _ = _split(saved_figures[-1])
    assert _labelled(ax, "start") and _labelled(ax, "goal") and not _labelled(ax, "flown track")


def test_the_picture_is_written_atomically(tmp_path, monkeypatch):
    """A failure half way through the picture leaves the old one whole, and no temporary file."""
    sc = load_scenario(find_input("mission3-loiter-r100", "scenario"))
    out = tmp_path / "f.png"
    draw_flight(out, Trajectory.from_rows([]), RecordingScene.of(sc))
    before = out.read_bytes()
    real = Figure.savefig

    def dies_half_way(fig, fh, *a, **kw):
        real(fig, fh, *a, **kw)
        fh.truncate(10)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", dies_half_way)
    with pytest.raises(OSError):
        draw_flight(out, Trajectory.from_rows([]), RecordingScene.of(sc), title="again")
    assert out.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["f.png"]
