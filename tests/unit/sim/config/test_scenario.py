"""Scenario loading: the shipped files validate; every bad input gives one located line per problem."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from skyscout.sim.config.scenario import load_scenario, shipped_scenarios
from skyscout.sim.config.yamlio import InputError, parse_yaml

GOOD = """\
name: t
map:
  extent_ne_m: [[0, 0], [1000, 1000]]
  no_fly:
    - polygon_ne_m: [[300, 200], [300, 400], [500, 400], [500, 200]]
    - circle: {center_ne_m: [700, 600], radius_m: 80}
start: {pos_ne_m: [100, 100], alt_m: 100, heading_deg: 0, airspeed_mps: 13}
goal: {pos_ne_m: [900, 900]}
planner:
  grid_m: 20
  search_radius_m: 60
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


def _problems(tmp_path: Path, text: str) -> list[str]:
    with pytest.raises(InputError) as info:
        load_scenario(_write(tmp_path, text))
    return [str(p) for p in info.value.problems]


@pytest.mark.parametrize("path", shipped_scenarios(), ids=lambda p: p.name)
def test_shipped_scenarios_validate(path):
    sc = load_scenario(path)
    # GIVEN a shipped file THEN its name is the file's, and its mission is what the name says:
    # missionN-* fly mission N without a goal; the map scenarios plan (mission 4) to a goal
    # inside the map, from a start outside every inflated zone
    assert sc.name == path.stem
    if path.name.startswith("mission"):
        assert sc.spec.mission.number == int(path.name[len("mission")]) and sc.goal_ne_m() is None
    else:
        assert sc.spec.mission.number == 4
        goal = np.asarray(sc.goal_ne_m())
        (n0, e0), (n1, e1) = np.asarray(sc.world().extent_ne_m)
        assert n0 < goal[0] < n1 and e0 < goal[1] < e1
        start = np.asarray(sc.spec.start.pos_ne_m, dtype=float)
        assert sc.world().clearance_m(start[None, :])[0] > sc.spec.planner.margin_m


def test_good_scenario_converts_degrees_once(tmp_path):
    sc = load_scenario(_write(tmp_path, GOOD.replace("heading_deg: 0", "heading_deg: 90")))
    assert sc.start_pose().heading_rad == pytest.approx(math.pi / 2, abs=1e-12)
    assert sc.initial_condition().heading_rad == pytest.approx(math.pi / 2, abs=1e-12)


# (replacement applied to GOOD, expected line, expected key path, fragment of the reason)
CORPUS = [
    ("  grid_m: 20\n", "  grid_m: 20\n  grid_mm: 3\n", 11, "planner.grid_mm", "unknown key"),
    ("  grid_m: 20\n", "  grid_m: twenty\n", 10, "planner.grid_m", "valid number"),
    ("  grid_m: 20\n", "  grid_m: .nan\n", 10, "planner.grid_m", "finite"),
    ("  grid_m: 20\n", "  grid_m: .inf\n", 10, "planner.grid_m", "finite"),
    ("  grid_m: 20\n", "  grid_m: 80\n", 10, "planner.grid_m", "smaller than planner.search_radius_m"),
    ("  search_radius_m: 60\n", "  search_radius_m: 60\n  min_turn_radius_m: 0\n", 12,
     "planner.min_turn_radius_m", "greater than 0"),
    ("  search_radius_m: 60\n", "  search_radius_m: 60\n  shortcut: yes\n", 12, "planner.shortcut", "boolean"),
    ("  grid_m: 20\n", "  grid_m: 20\n  grid_m: 10\n", 11, "planner.grid_m", "duplicate key"),
    ("start: {pos_ne_m: [100, 100]", "start: {pos_ne_m: [-50, 100]", 7, "start.pos_ne_m", "outside map.extent_ne_m"),
    ("goal: {pos_ne_m: [900, 900]}", "goal: {pos_ne_m: [400, 300]}", 8, "goal.pos_ne_m", "inside a no-fly zone"),
    ("goal: {pos_ne_m: [900, 900]}", "goal: {pos_ne_m: [400, 410]}", 8, "goal.pos_ne_m", "within planner.margin_m"),
    ("    - polygon_ne_m: [[300, 200], [300, 400], [500, 400], [500, 200]]",
     "    - polygon_ne_m: [[300, 200], [300, 400]]", 5, "map.no_fly[0]", "3"),
    ("    - polygon_ne_m: [[300, 200], [300, 400], [500, 400], [500, 200]]",
     "    - polygon_ne_m: [[300, 200], [500, 400], [300, 400], [500, 200]]", 5, "map.no_fly[0]", "self-intersect"),
    ("radius_m: 80", "radius_m: -80", 6, "map.no_fly[1].circle.radius_m", "greater than 0"),
    ("heading_deg: 0,", "heading_deg: '0',", 7, "start.heading_deg", "valid number"),
    ("name: t\n", "", 1, "name", "required key is missing"),
    ("name: t\n", "name: t\nlinear_sideslip_row: thesis\n", 2, "linear_sideslip_row", "physical"),
    ("  search_radius_m: 60\n", "  search_radius_m: 60\n  start_fan_m: -5\n", 12, "planner.start_fan_m",
     "greater than or equal to 0"),
]


@pytest.mark.parametrize("old,new,line,path,reason", CORPUS, ids=[c[3] + ":" + c[4] for c in CORPUS])
def test_bad_input_is_located(tmp_path, old, new, line, path, reason):
    assert old in GOOD, "corpus entry no longer matches the good scenario"
    problems = _problems(tmp_path, GOOD.replace(old, new, 1))
    hits = [p for p in problems if f":{line}: {path}" in p and reason.lower() in p.lower()]
    assert hits, f"expected line {line} {path} '{reason}' in {problems}"
    for p in problems:
        assert re.match(r"^.+\.yaml(:\d+)?: ", p), p


def test_every_problem_reported_at_once(tmp_path):
    text = GOOD.replace("  grid_m: 20\n", "  grid_m: -1\n  bogus: 1\n").replace("alt_m: 100", "alt_m: .nan")
    problems = _problems(tmp_path, text)
    # THEN all three, each at its line and key, in one report
    assert [p.split(": ")[0].rsplit(":", 1)[1] + " " + p.split(": ")[1] for p in problems] == [
        "7 start.alt_m", "10 planner.grid_m", "11 planner.bogus"], problems


def test_exponent_floats_and_yaml12_booleans():
    doc = parse_yaml("a: 1e3\nb: 010\nc: yes\nd: 'true'\ne: true\n")
    assert doc.data == {"a": 1000.0, "b": 10, "c": "yes", "d": "true", "e": True}


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(InputError) as info:
        load_scenario(tmp_path / "missing.yaml")
    assert "cannot read file" in str(info.value)
    bad = _write(tmp_path, "name: [unclosed\n")
    with pytest.raises(InputError) as info:
        load_scenario(bad)
    assert "not valid YAML" in str(info.value)
    empty = _write(tmp_path, "")
    with pytest.raises(InputError):
        load_scenario(empty)


def test_start_course_is_held_in_a_crosswind(tmp_path):
    """GIVEN a 5 m/s wind from the east and a start course north WHEN the initial condition is
    built THEN the heading is crabbed right by asin(5/13) so the ground track runs north."""
    text = GOOD + "wind: {speed_mps: 5.0, from_deg: 90}\n"
    ic = load_scenario(_write(tmp_path, text)).initial_condition()
    assert ic.heading_rad == pytest.approx(math.asin(5.0 / 13.0), abs=1e-12)
    ground = 13.0 * np.array([math.cos(ic.heading_rad), math.sin(ic.heading_rad)]) + np.array(ic.wind_ned_mps[:2])
    assert ground[1] == pytest.approx(0.0, abs=1e-9) and ground[0] > 0.0
    too_windy = GOOD + "wind: {speed_mps: 14.0, from_deg: 90}\n"
    problems = _problems(tmp_path, too_windy)
    assert any("wind.speed_mps" in p and "crosswind" in p for p in problems), problems


def test_linear_sideslip_row_reaches_the_surrogate(tmp_path):
    """The scenario key picks the surrogate's sideslip equation; the default is the physical one."""
    from skyscout.sim.flight.fly import make_plant

    sc = load_scenario(_write(tmp_path, GOOD + "plant: linear\n"))
    assert make_plant("linear", sc, 0).sideslip_row == "physical"
    sc = load_scenario(_write(tmp_path, GOOD + "plant: linear\nlinear_sideslip_row: identified\n"))
    assert make_plant("linear", sc, 0).sideslip_row == "identified"


def test_planner_start_fan_reaches_the_planner(tmp_path):
    sc = load_scenario(_write(tmp_path, GOOD))
    assert sc.planner_params().start_fan_m == 100.0
    sc = load_scenario(_write(tmp_path, GOOD + "  start_fan_m: 0\n"))
    assert sc.planner_params().start_fan_m == 0.0
