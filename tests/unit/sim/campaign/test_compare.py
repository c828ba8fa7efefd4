"""`skyscout campaign C --compare-plants` (sim.campaign.compare): each run drawn once and flown on both
plants, the comparison's counts and percentiles, the files it writes and its one-line refusals."""

from __future__ import annotations

import csv
import json
import math

import pytest

from skyscout.sim.campaign import compare
from skyscout.sim.config.campaign_spec import draw_overrides, load_campaign, run_seeds
from skyscout.sim.core import resources

BASE = (resources.scenario_dir() / "map1-heading0.yaml").as_posix()
CAMPAIGN = f"""\
name: tiny-compare
base: {BASE}
n_runs: {{n_runs}}
master_seed: 777
wall_limit_s: 120
overrides: {{{{duration_s: {{duration_s}}}}}}
dispersions:
  plant: {{{{choice: [linear, jsbsim]}}}}
  wind:
    speed_mps: {{{{uniform: [0, 4]}}}}
    from_deg: {{{{uniform: [0, 360]}}}}
    turbulence: {{{{choice: [light, moderate]}}}}
  start: {{{{north_offset_m: {{{{uniform: [-20, 20]}}}}, heading_offset_deg: {{{{uniform: [-30, 30]}}}}}}}}
criteria:
  run:
    reached_goal: false
    statuses: [ok, timeout]
    bands: {{{{xte_max_m: {{{{max: {{xte_max}}}}}}}}}}
  campaign: {{{{pass_rate_min: 0.0, bound: point}}}}
"""


def _write(tmp_path, n_runs=8, duration_s=5.0, xte_max=15.0):
    p = tmp_path / "c.yaml"
    p.write_text(CAMPAIGN.format(n_runs=n_runs, duration_s=duration_s, xte_max=xte_max))
    return p


def test_each_half_draws_every_run_as_the_campaign_does_but_on_its_plant(tmp_path):
    # GIVEN a campaign that draws the plant per run
    c = load_campaign(_write(tmp_path))
    seeds = run_seeds(c.spec.master_seed, c.spec.n_runs)
    drawn = [draw_overrides(c.spec, c.base_raw, s) for s in seeds]
    assert {d["plant"] for d in drawn} == {"linear", "jsbsim"}  # the draw really varies
    # WHEN it is put on each plant THEN every run flies that plant, with every other draw unchanged
    for plant in compare.PLANTS:
        half = compare.on_plant(c, plant)
        for s, d in zip(seeds, drawn):
            h = draw_overrides(half.spec, half.base_raw, s)
            assert h["plant"] == plant
            assert {k: v for k, v in h.items() if k != "plant"} == {k: v for k, v in d.items() if k != "plant"}


def _rec(i, passed, xte_max, clearance=5.0, status="ok"):
    return {"index": i, "seed": 100 + i, "passed": passed, "status": status,
            "failed_checks": [] if passed else [f"xte_max_m {xte_max} outside [max 15]"],
            "metrics": {"xte_rms_m": xte_max / 4, "xte_max_m": xte_max, "xte_p95_m": xte_max / 2,
                        "min_clearance_m": clearance}}


def test_comparison_counts_agreement_and_lists_the_runs_that_disagree():
    # GIVEN 4 runs: both pass, both fail, only linear passes, only jsbsim passes
    lin = [_rec(0, True, 4.0), _rec(1, False, 20.0), _rec(2, True, 6.0), _rec(3, False, 16.0)]
    jsb = [_rec(0, True, 2.0), _rec(1, False, 30.0), _rec(2, False, 18.0), _rec(3, True, 8.0, math.nan)]
    c = compare.compare_records({"linear": lin, "jsbsim": jsb})
    a = c["agreement"]
    # THEN two of four agree, each kind counted once, runs 2 and 3 listed as disagreeing
    assert (a["n_runs"], a["n_agree"], a["fraction"]) == (4, 2, 0.5)
    assert (a["both_pass"], a["both_fail"], a["linear_only_passes"], a["jsbsim_only_passes"]) == (1, 1, 1, 1)
    assert c["disagreements"] == [2, 3]
    # and the percentiles are each plant's own (a NaN clearance is left out, not counted)
    assert c["metrics"]["xte_max_m"]["linear"]["max"] == 20.0 and c["metrics"]["xte_max_m"]["jsbsim"]["max"] == 30.0
    assert c["metrics"]["xte_max_m"]["jsbsim"]["p50"] == pytest.approx(13.0)
    assert c["metrics"]["min_clearance_m"]["jsbsim"]["n"] == 3
    # and the paired ratio is run by run: 4/2, 20/30, 6/18, 16/8
    assert c["paired_ratio_linear_over_jsbsim"]["xte_max_m"]["max"] == pytest.approx(2.0)
    assert c["paired_ratio_linear_over_jsbsim"]["xte_max_m"]["min"] == pytest.approx(1 / 3)
    lines = compare.table_lines(c)
    assert lines[0].startswith("verdicts agree in 2/4 runs (50.0 %)")
    assert sum(line.startswith("  run ") for line in lines) == 2


def test_paired_ratios_leave_out_runs_a_plant_ended_at_its_start_and_columns_stay_apart():
    """GIVEN a run JSBSim ended at its first step ('envelope', XTE ~1e-10 m: no track to compare) WHEN
    compared THEN the run-by-run ratios leave it out (its 1e11 was printed glued to the column before
    it), and every printed number keeps a space before it, however wide."""
    lin = [_rec(0, True, 4.0), _rec(1, False, 6.0)]
    jsb = [_rec(0, True, 2.0), _rec(1, False, 6e-11, 219.0, status="envelope")]
    c = compare.compare_records({"linear": lin, "jsbsim": jsb})
    assert c["paired_ratio_linear_over_jsbsim"]["xte_max_m"]["n"] == 1
    assert c["paired_ratio_linear_over_jsbsim"]["xte_max_m"]["max"] == pytest.approx(2.0)
    assert compare._num(47808790700.27) == " 4.78e+10" and compare._num(1.12) == "    1.12"
    assert compare._num(0.808) == "    0.81" and compare._num(12345.678) == " 1.23e+04"
    assert compare._num(math.nan) == "       -"


@pytest.mark.slow  # ~30 s: two campaign folders, each with its worker start-up and report (the runs take < 1 s)
@pytest.mark.jsbsim
def test_compare_plants_flies_a_tiny_campaign_on_both_plants(tmp_path, capsys):
    """GIVEN a 2-run, 5 s campaign that draws its plant WHEN `campaign --compare-plants` THEN both
    halves fly every run with the same seed and overrides (the plant aside), and compare.json/.csv
    and the table say how the verdicts agree."""
    from skyscout.sim.cli.main import main

    c = _write(tmp_path, n_runs=2, duration_s=5.0)
    out = tmp_path / "cmp"
    pytest.importorskip("jsbsim")
    code = main(["campaign", str(c), "--out", str(out), "--workers", "1", "--compare-plants"])
    assert code == 0, capsys.readouterr()
    printed = capsys.readouterr().out
    assert "verdicts agree in " in printed and "xte_max_m" in printed
    runs = {}
    for plant in compare.PLANTS:
        recs = [json.loads((out / plant / "runs" / f"run_{i:05d}.json").read_text()) for i in range(2)]
        assert all(r["overrides"]["plant"] == plant for r in recs)
        runs[plant] = recs
    for a, b in zip(runs["linear"], runs["jsbsim"]):
        assert a["seed"] == b["seed"]
        assert {k: v for k, v in a["overrides"].items() if k != "plant"} == \
               {k: v for k, v in b["overrides"].items() if k != "plant"}
    doc = json.loads((out / "compare.json").read_text())
    assert doc["agreement"]["n_runs"] == 2 and doc["campaign"] == "tiny-compare"
    assert [r["index"] for r in doc["runs"]] == [0, 1]
    rows = list(csv.DictReader((out / "compare.csv").open()))
    assert [int(r["index"]) for r in rows] == [0, 1]
    assert all(float(r["jsbsim_xte_max_m"]) > 0 and float(r["linear_xte_max_m"]) > 0 for r in rows)


def test_a_folder_of_the_other_kind_is_refused_in_one_line(tmp_path, capsys):
    # GIVEN a folder holding a comparison (DIR/linear/manifest.json) and one holding a plain campaign
    from skyscout.sim.cli.main import main

    c = _write(tmp_path, n_runs=1)
    cmp_dir, plain = tmp_path / "cmp", tmp_path / "plain"
    (cmp_dir / "linear").mkdir(parents=True)
    (cmp_dir / "linear" / "manifest.json").write_text("{}")
    plain.mkdir()
    (plain / "manifest.json").write_text("{}")
    # WHEN a plain campaign is pointed at the first and --compare-plants at the second
    # THEN each refuses in one line, exit 2, before flying anything
    for args, says in ((["--out", str(cmp_dir)], "holds a --compare-plants campaign"),
                       (["--out", str(plain), "--compare-plants"], "holds a single-plant campaign")):
        capsys.readouterr()
        assert main(["campaign", str(c), *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and says in err[0] and "Traceback" not in err[0]
    assert not (plain / "linear").exists() and not (cmp_dir / "jsbsim").exists()
