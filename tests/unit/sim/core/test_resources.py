"""The shipped data is found through the package (importlib.resources), in a checkout and in the
wheel alike: the aircraft loads in plain JSBSim, shipped scenarios and campaigns resolve by name,
and the wheel carries everything a user needs to fly."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import skyscout
from skyscout.sim.config.campaign_spec import load_campaign
from skyscout.sim.config.scenario import load_scenario
from skyscout.sim.core import resources

ROOT = Path(__file__).resolve().parents[4]


@pytest.mark.jsbsim
def test_plain_jsbsim_loads_the_skyscout_from_aircraft_root():
    jsbsim = pytest.importorskip("jsbsim")
    fdm = jsbsim.FGFDMExec(str(skyscout.aircraft_root()))
    fdm.set_debug_level(0)
    assert fdm.load_model("skyscout")
    assert fdm.get_propulsion().get_num_engines() >= 1


def test_every_shipped_scenario_and_campaign_resolves_by_name_and_loads():
    assert len(resources.shipped_scenarios()) >= 10 and len(resources.shipped_campaigns()) >= 3
    for path in resources.shipped_scenarios():
        assert resources.find_input(path.stem, "scenario") == path
        assert resources.find_input(path.name, "scenario") == path
        load_scenario(resources.find_input(path.stem, "scenario"))
    for path in resources.shipped_campaigns():
        assert load_campaign(resources.find_input(path.stem, "campaign")).spec.name == path.stem


def test_a_path_wins_over_a_shipped_name_and_an_unknown_name_stays_as_given(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "map1-heading0").write_text("name: mine\n")
    assert resources.find_input("map1-heading0", "scenario") == Path("map1-heading0")  # the user's file
    assert resources.find_input("no-such-scenario", "scenario") == Path("no-such-scenario")
    assert resources.find_input("sub/map1-heading0", "scenario") == Path("sub/map1-heading0")  # a path


def test_public_api_names_resolve():
    for name in skyscout.__all__:
        assert getattr(skyscout, name) is not None, name
    with pytest.raises(AttributeError):
        skyscout.no_such_name  # noqa: B018


@pytest.mark.slow
def test_the_wheel_carries_the_aircraft_scenarios_campaigns_and_license(tmp_path):
    """Regression: the wheel held only sim, gnc and planner, and `fly` died on a missing aircraft."""
    res = subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", str(tmp_path),
                          str(ROOT)], capture_output=True, text=True, timeout=600)
    if res.returncode != 0 and "No matching distribution" in res.stderr:
        pytest.skip("no package registry to fetch the build backend from")
    assert res.returncode == 0, res.stderr
    (wheel,) = tmp_path.glob("skyscout-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for need in ("skyscout/__init__.py", "skyscout/aircraft/skyscout/skyscout.xml",
                 "skyscout/aircraft/skyscout/identified.yaml", "skyscout/sim/cli/main.py",
                 "skyscout/gnc/fcc.py", "skyscout/planner/astar.py"):
        assert need in names, need
    engines = {n for n in names if n.startswith("skyscout/aircraft/skyscout/Engines/")}
    assert {Path(n).name for n in engines} == {p.name for p in (resources.aircraft_dir() / "Engines").glob("*.xml")}
    assert {Path(n).name for n in names if n.startswith("skyscout/scenarios/") and n.endswith(".yaml")} == {
        p.name for p in resources.shipped_scenarios()}
    assert {Path(n).name for n in names if n.startswith("skyscout/campaigns/") and n.endswith(".yaml")} == {
        p.name for p in resources.shipped_campaigns()}
    assert any(n.endswith(".dist-info/licenses/LICENSE") or n.endswith(".dist-info/LICENSE") for n in names)
    assert not any(n.startswith(("sim/", "gnc/", "planner/")) for n in names), "top-level names would collide"
