"""Campaign files: shipped campaigns validate, bad input gives located lines, seeds and draws are
reproducible per run and independent of everything else."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skyscout.sim.config.campaign_spec import CampaignSpec, draw_overrides, load_campaign, run_seeds
from skyscout.sim.config.yamlio import InputError
from skyscout.sim.core import resources

CAMPAIGN_DIR = resources.campaign_dir()
BASE = (resources.scenario_dir() / "map1-heading0.yaml").as_posix()

GOOD = f"""\
name: t
base: {BASE}
n_runs: 4
master_seed: 7
overrides: {{plant: linear, duration_s: 20}}
dispersions:
  wind:
    speed_mps: {{uniform: [0, 6]}}
    from_deg: {{uniform: [0, 360]}}
    turbulence: {{choice: [none, light], weights: [1, 3]}}
    gusts: {{count: {{choice: [0, 1, 2]}}, start_s: {{uniform: [1, 10]}}, length_m: 40, \
amplitude_mps: {{normal: [3, 1], clip: [0, 5]}}}}
  start: {{north_offset_m: {{uniform: [-20, 20]}}, east_offset_m: {{uniform: [-20, 20]}}, \
heading_offset_deg: {{uniform: [-30, 30]}}}}
criteria:
  run:
    bands: {{xte_max_m: {{max: 30}}, min_clearance_m: {{min: 0}}}}
  campaign: {{pass_rate_min: 0.8}}
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "c.yaml"
    p.write_text(text)
    return p


def _problems(tmp_path: Path, text: str) -> list[str]:
    with pytest.raises(InputError) as info:
        load_campaign(_write(tmp_path, text))
    return [str(p) for p in info.value.problems]


@pytest.mark.parametrize("path", sorted(CAMPAIGN_DIR.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_campaigns_validate_and_disperse_wind(path):
    c = load_campaign(path)
    assert c.spec.n_runs >= 100  # a campaign worth its name; the thesis-site ones are 200 runs
    assert c.base_path.is_file()
    o = draw_overrides(c.spec, c.base_raw, c.seeds()[0])
    assert "wind" in o
    if path.name.endswith("-wind.yaml"):  # the thesis-site wind campaigns also disperse the start
        assert "start" in o and "gusts" in o["wind"]


def test_good_campaign_loads(tmp_path):
    c = load_campaign(_write(tmp_path, GOOD))
    assert c.spec.n_runs == 4 and c.base_raw["name"] == "map1-heading0"


# (replacement in GOOD, expected line, key path, fragment of the reason)
CORPUS = [
    ("n_runs: 4", "n_runs: 0", 3, "n_runs", "greater than or equal to 1"),
    ("n_runs: 4", "n_runs: '4'", 3, "n_runs", "valid integer"),
    ("master_seed: 7", "master_seed: -1", 4, "master_seed", "greater than or equal to 0"),
    ("master_seed: 7\n", "master_seed: 7\nmaster_seed: 8\n", 5, "master_seed", "duplicate key"),
    ("name: t\n", "name: t\nn_run: 3\n", 2, "n_run", "unknown key"),
    ("[0, 6]", "[6, 0]", 8, "dispersions.wind.speed_mps", "high >= low"),
    ("[0, 6]", "[0, .nan]", 8, "dispersions.wind.speed_mps.uniform[1]", "finite"),
    ("{uniform: [0, 6]}", "{uniform: [0, 6], normal: [1, 1]}", 8, "dispersions.wind.speed_mps.normal", "unknown key"),
    ("{uniform: [0, 6]}", "{triangular: [0, 6]}", 8, "dispersions.wind.speed_mps", "expected a number"),
    ("[none, light], weights: [1, 3]", "[none, lite]", 10, "dispersions.wind.turbulence.choice[1]", "'light'"),
    ("weights: [1, 3]", "weights: [1, 3, 1]", 10, "dispersions.wind.turbulence", "weights has 3 entries"),
    ("[3, 1]", "[3, -1]", 11, "dispersions.wind.gusts.amplitude_mps", "sigma >= 0"),
    ("heading_offset_deg", "heading_ofset_deg", 12, "dispersions.start.heading_ofset_deg", "unknown key"),
    ("xte_max_m: {max: 30}", "xte_maxx_m: {max: 30}", 15, "criteria.run.bands.xte_maxx_m", "Input should be"),
    ("xte_max_m: {max: 30}", "xte_max_m: {}", 15, "criteria.run.bands.xte_max_m", "needs min, max"),
    ("pass_rate_min: 0.8", "pass_rate_min: 1.5", 16, "criteria.campaign.pass_rate_min", "less than or equal to 1"),
    (f"base: {BASE}", "base: nowhere.yaml", 2, "base", "no such scenario file"),
    ("duration_s: 20", "duration_s: -5", 5, "overrides", "duration_s"),
    ("plant: linear,", "plant: lin,", 5, "overrides", "plant"),
]


@pytest.mark.parametrize("old,new,line,path,reason", CORPUS, ids=[c[3] + ":" + c[4][:12] for c in CORPUS])
def test_bad_campaign_is_located(tmp_path, old, new, line, path, reason):
    assert old in GOOD
    problems = _problems(tmp_path, GOOD.replace(old, new, 1))
    hits = [p for p in problems if f"c.yaml:{line}: {path}:" in p and reason in p]
    assert hits, problems


def test_dispersion_the_base_scenario_cannot_take_is_rejected_at_load(tmp_path):
    """A dispersion key the scenario does not know would fail all runs: an error up front."""
    text = GOOD.replace("overrides: {plant: linear, duration_s: 20}", "overrides: {plant: linear, windd: {}}")
    problems = _problems(tmp_path, text)
    assert any("c.yaml:5: overrides:" in p and "windd" in p for p in problems), problems


def test_run_seeds_do_not_depend_on_n_runs():
    a, b = run_seeds(12345, 10), run_seeds(12345, 200)
    assert a == b[:10]
    assert len(set(b)) == 200  # 63-bit seeds: a collision among 200 would be a bug
    assert all(0 <= s < 2**63 for s in b)
    assert run_seeds(12346, 10) != a


def test_draws_are_per_run_and_per_quantity(tmp_path):
    """GIVEN one run seed, the draw is identical every time; turning another dispersion off does
    not change this one's value (each quantity has its own stream)."""
    c = load_campaign(_write(tmp_path, GOOD))
    seed = c.seeds()[2]
    o1 = draw_overrides(c.spec, c.base_raw, seed)
    assert o1 == draw_overrides(c.spec, c.base_raw, seed)
    fewer = c.spec.model_copy(update={"dispersions": c.spec.dispersions.model_copy(update={"start": None})})
    o2 = draw_overrides(fewer, c.base_raw, seed)
    assert o2["wind"] == o1["wind"] and "start" not in o2
    assert draw_overrides(c.spec, c.base_raw, c.seeds()[3]) != o1


def test_draws_follow_their_distributions(tmp_path):
    """Over 2000 seeded runs the draws stay in their ranges and the weights show up."""
    c = load_campaign(_write(tmp_path, GOOD))
    draws = [draw_overrides(c.spec, c.base_raw, s) for s in run_seeds(99, 2000)]
    speed = np.array([d["wind"]["speed_mps"] for d in draws])
    assert speed.min() >= 0.0 and speed.max() <= 6.0
    assert speed.mean() == pytest.approx(3.0, abs=0.15)  # 0.15 m/s ~ 4 standard errors of the mean of U(0, 6)
    frac_light = np.mean([d["wind"]["turbulence"] == "light" for d in draws])
    assert frac_light == pytest.approx(0.75, abs=0.04)  # weights 1:3; 0.04 ~ 4 sigma for n=2000
    heading = np.array([d["start"]["heading_deg"] for d in draws])
    assert np.all(np.abs(heading) <= 30.0 + 1e-9)  # base heading 0 deg, offset +/-30 deg
    pos = np.array([d["start"]["pos_ne_m"] for d in draws])
    assert np.all(np.abs(pos - 100.0) <= 20.0 + 1e-9)  # base start [100, 100] m, +/-20 m
    counts = np.array([len(d["wind"]["gusts"]) for d in draws])
    assert set(counts) == {0, 1, 2}
    amp = np.array([g["amplitude_mps"] for d in draws for g in d["wind"]["gusts"]])
    assert amp.min() >= 0.0 and amp.max() <= 5.0  # clipped normal


def test_heading_offsets_wrap_into_scenario_range(tmp_path):
    """A base heading near 180 deg plus an offset stays in [-180, 180) (the scenario accepts +/-360,
    but the wrapped value is what the planner would use anyway)."""
    c = load_campaign(_write(tmp_path, GOOD))
    base = dict(c.base_raw, start=dict(c.base_raw["start"], heading_deg=175.0))
    hs = [draw_overrides(c.spec, base, s)["start"]["heading_deg"] for s in run_seeds(5, 300)]
    assert all(-180.0 <= h < 180.0 for h in hs)
    assert any(h < -150.0 for h in hs) and any(h > 150.0 for h in hs)


def test_config_hash_tracks_the_campaign_and_the_base(tmp_path):
    c1 = load_campaign(_write(tmp_path, GOOD))
    c2 = load_campaign(_write(tmp_path, GOOD.replace("master_seed: 7", "master_seed: 8")))
    assert c1.config_hash() == load_campaign(_write(tmp_path, GOOD)).config_hash()
    assert c1.config_hash() != c2.config_hash()
    # the spec survives its own JSON form (what the manifest stores) unchanged
    assert CampaignSpec.model_validate(c1.spec.model_dump(mode="json"), strict=False) == c1.spec


def test_threat_dispersion_needs_threat_zones_in_the_base(tmp_path):
    text = GOOD.replace("  start: {north", "  threats: {appear_s: {uniform: [5, 40]}}\n  start: {north")
    problems = _problems(tmp_path, text)
    assert any("c.yaml:" in p and "dispersions.threats" in p and "no threats.zones" in p for p in problems), problems


@pytest.mark.parametrize(
    "bound,method",
    [("clopper_pearson", "clopper_pearson"), ("wilson", "wilson"), ("wilson_lower", "wilson"), ("point", "point")],
)
def test_campaign_bounds_and_the_old_wilson_lower(tmp_path, bound, method):
    """criteria.campaign.bound takes clopper_pearson, wilson and point, and still the old spelling
    wilson_lower (shipped campaigns and users' files use it), which is judged as wilson; the value
    is kept as written, so an old file keeps its config hash."""
    text = GOOD.replace("campaign: {pass_rate_min: 0.8}", f"campaign: {{pass_rate_min: 0.8, bound: {bound}}}")
    c = load_campaign(_write(tmp_path, text))
    assert c.spec.criteria.campaign.bound == bound and c.spec.criteria.campaign.method == method
    assert c.spec.model_dump(mode="json")["criteria"]["campaign"]["bound"] == bound


def test_campaign_bound_defaults_to_clopper_pearson(tmp_path):
    c = load_campaign(_write(tmp_path, GOOD))
    assert c.spec.criteria.campaign.bound == "clopper_pearson" and c.spec.criteria.campaign.confidence == 0.95


def test_unknown_bound_is_located(tmp_path):
    text = GOOD.replace("campaign: {pass_rate_min: 0.8}", "campaign: {pass_rate_min: 0.8, bound: wilsn}")
    problems = _problems(tmp_path, text)
    assert any("c.yaml:16: criteria.campaign.bound:" in p and "'clopper_pearson'" in p for p in problems), problems


@pytest.mark.parametrize("path", sorted(CAMPAIGN_DIR.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_campaigns_state_their_bound(path):
    """The default changed to clopper_pearson: every shipped campaign says which bound it means."""
    assert any(line.strip().startswith("bound:") for line in path.read_text().splitlines())
