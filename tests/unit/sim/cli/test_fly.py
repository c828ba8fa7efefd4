"""`skyscout fly` / `replay` --out: a folder holding another scenario's outputs (or files that are
not a flight's) is refused in one line before any work, unless --force; a re-run writes over its own."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from skyscout.sim.cli.fly import foreign_outputs
from skyscout.sim.cli.main import main

SHORT = """\
name: {name}
description: a short loiter on the linear plant
origin: {{lat_deg: 37.20, lon_deg: 126.83, alt_m: 0.0}}
map:
  extent_ne_m: [[-2000, -2000], [2000, 2000]]
start: {{pos_ne_m: [0, -100], alt_m: 100, heading_deg: 0, airspeed_mps: 13}}
mission: {{number: 3, loiter_radius_m: 100}}
plant: linear
duration_s: 1
"""


def _scenario(folder: Path, name: str) -> Path:
    p = folder / f"{name}.yaml"
    p.write_text(SHORT.format(name=name))
    return p


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _problems(capsys) -> list[str]:
    return [line for line in capsys.readouterr().err.strip().splitlines() if "compiling" not in line]


def test_another_scenarios_folder_is_refused_before_any_work_unless_force(tmp_path, capsys):
    # GIVEN a folder that a flight of short-a wrote
    a, b = _scenario(tmp_path, "short-a"), _scenario(tmp_path, "short-b")
    out = tmp_path / "out"
    assert main(["fly", str(a), "--out", str(out)]) == 0
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "short-a"
    # WHEN short-a is flown there again THEN it is a re-run: no --force needed
    assert main(["fly", str(a), "--out", str(out)]) == 0
    before = _snapshot(out)
    capsys.readouterr()
    # WHEN short-b is flown there (with a recording asked for elsewhere) THEN one line, exit 2,
    # nothing flown or written (no recording either)
    assert main(["fly", str(b), "--out", str(out), "--rrd", str(tmp_path / "b.rrd")]) == 2
    assert _problems(capsys) == [f"--out: holds the outputs of another scenario, 'short-a' (its metrics.json); give "
                                 f"another --out, or --force to write over it (got '{out}')"]
    assert _snapshot(out) == before and not (tmp_path / "b.rrd").exists()
    assert capsys.readouterr().out == ""
    # WHEN --force THEN short-b's outputs replace short-a's
    assert main(["fly", str(b), "--out", str(out), "--force"]) == 0
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "short-b"


def test_a_folder_of_other_files_is_refused_and_the_default_folder_too(tmp_path, capsys, monkeypatch):
    a = _scenario(tmp_path, "short-a")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("my notes")
    assert main(["fly", str(a), "--out", str(mine)]) == 2
    assert _problems(capsys) == [f"--out: holds files that are not a flight's outputs ('notes.txt'); give another "
                                 f"--out, or --force to write over it (got '{mine}')"]
    assert _snapshot(mine) == {"notes.txt": b"my notes"}
    # the default folder out/<name> is held to the same rule, and the line says it was the default
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out" / "short-a").mkdir(parents=True)
    (tmp_path / "out" / "short-a" / "metrics.json").write_text(json.dumps({"scenario": "other", "status": "ok",
                                                                           "seed": 0}))
    assert main(["fly", str(a)]) == 2
    assert _problems(capsys) == ["--out: the default output folder holds the outputs of another scenario, 'other' "
                                 "(its metrics.json); give --out, or --force to write over it (got 'out/short-a')"]


def test_what_a_flight_may_write_over(tmp_path):
    out = tmp_path / "short-a"
    assert foreign_outputs(out, "short-a") is None  # new
    out.mkdir()
    assert foreign_outputs(out, "short-a") is None  # empty
    (out / "trajectory.csv").write_text("t_s\n")
    (out / "plan.json").write_text("{}")
    (out / ".metrics.json.abc123").write_text("")  # an atomic write's temporary file
    assert foreign_outputs(out, "short-b") is None  # an interrupted run (no metrics.json): replaced whole
    (out / "flight.rrd").write_text("")
    assert "('flight.rrd')" in foreign_outputs(out, "short-b")
    assert foreign_outputs(out, "short-b", own={"flight.rrd"}) is None  # this command's own --rrd
    for doc in ("not json", "[1, 2]", '{"a": 1}'):
        (out / "metrics.json").write_text(doc)
        assert foreign_outputs(out, "short-a") == "holds a metrics.json that is not a skyscout flight's"
    # metrics.json of an older skyscout names no scenario: the folder's name says whose it is
    (out / "metrics.json").write_text('{"status": "ok", "seed": 0}')
    assert foreign_outputs(out, "short-a") is None
    assert "names no scenario" in foreign_outputs(out, "short-b")
    (out / "metrics.json").write_text('{"scenario": "short-a", "status": "ok", "seed": 0}')
    assert foreign_outputs(out, "short-a") is None  # its own folder, whatever else it holds
    assert "another scenario, 'short-a'" in foreign_outputs(out, "short-b")


def test_force_leaves_no_plan_of_the_earlier_flight(tmp_path):
    """A mission-3 flight forced into a mission-4 flight's folder: the old plan.json must not pass
    for this flight's (metrics.json and trajectory.csv are replaced, plan.json removed)."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "plan.json").write_text('{"status": "ok"}')
    (out / "metrics.json").write_text('{"scenario": "map1", "status": "ok", "seed": 0}')
    assert main(["fly", str(_scenario(tmp_path, "short-a")), "--out", str(out), "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "trajectory.csv", "trajectory.parquet"]


CAMPAIGN = """\
name: tiny
base: {base}
n_runs: 2
master_seed: 7
overrides: {{duration_s: 1}}
dispersions:
  wind: {{speed_mps: {{uniform: [0, 3]}}}}
criteria:
  campaign: {{pass_rate_min: 0.0, bound: point}}
"""


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign")
    base = _scenario(folder, "short-a")
    (folder / "c.yaml").write_text(CAMPAIGN.format(base=base))
    assert main(["campaign", str(folder / "c.yaml"), "--out", str(folder / "out"), "--workers", "1"]) in (0, 1)
    return folder / "out"


def test_replay_out_follows_the_same_rule(campaign_dir, tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["replay", str(campaign_dir), "--run", "0", "--out", str(out)]) in (0, 1)
    assert main(["replay", str(campaign_dir), "--run", "1", "--out", str(out)]) in (0, 1)  # the same scenario
    (out / "metrics.json").write_text('{"scenario": "other", "status": "ok", "seed": 0}')
    capsys.readouterr()
    assert main(["replay", str(campaign_dir), "--run", "0", "--out", str(out)]) == 2
    assert _problems(capsys)[0].startswith("--out: holds the outputs of another scenario, 'other'")
    assert main(["replay", str(campaign_dir), "--run", "0", "--out", str(out), "--force"]) in (0, 1)


def test_png_draws_the_flight_and_is_checked_with_the_other_outputs_before_any_work(tmp_path, capsys):
    a = _scenario(tmp_path, "short-a")
    out = tmp_path / "out"
    png = out / "flight.png"
    assert main(["fly", str(a), "--out", str(out), "--png", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"picture: {png}" in capsys.readouterr().out
    # GIVEN outputs that would clash or cannot be written WHEN fly starts THEN one line each, exit 2
    (tmp_path / "a_file").write_text("x")
    for png_arg, line in ((out / "metrics.json", "--png: names the same file as --out's metrics.json"),
                          (tmp_path / "a_file" / "f.png", "--png: ")):
        before = _snapshot(out)
        assert main(["fly", str(a), "--out", str(out), "--png", str(png_arg)]) == 2
        (problem,) = _problems(capsys)
        assert problem.startswith(line), problem
        assert _snapshot(out) == before


def test_a_flights_trajectory_csv_ends_with_its_geography(tmp_path):
    from skyscout.gnc.frames import ZeroLlh, ned_to_llh

    out = tmp_path / "out"
    assert main(["fly", str(_scenario(tmp_path, "short-a")), "--out", str(out)]) == 0
    header, *rows = (out / "trajectory.csv").read_text().splitlines()
    assert header.split(",")[-4:] == ["nav_r_radps", "lat_deg", "lon_deg", "alt_msl_m"]
    names = header.split(",")
    for line in rows[:: max(1, len(rows) // 5)]:
        v = dict(zip(names, map(float, line.split(","))))
        lat, lon, alt = ned_to_llh(v["pos_n_m"], v["pos_e_m"], -v["alt_m"], ZeroLlh(37.20, 126.83, 0.0))
        # the positions are printed to 9 digits (~1e-5 m), the geography to 1e-9 deg
        assert (v["lat_deg"], v["lon_deg"], v["alt_msl_m"]) == pytest.approx((lat, lon, alt), abs=2e-9)


def test_a_recording_named_as_the_parquet_trajectory_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    a = _scenario(tmp_path, "short-a")
    assert main(["fly", str(a), "--out", str(out), "--rrd", str(out / "trajectory.parquet")]) == 2
    assert _problems(capsys) == [f"--rrd: names the same file as --out's trajectory.parquet: one would replace the "
                                 f"other (got '{out / 'trajectory.parquet'}')"]
    assert not out.exists()
    assert main(["fly", str(a), "--out", str(out)]) == 0
    assert (out / "trajectory.parquet").is_file()
