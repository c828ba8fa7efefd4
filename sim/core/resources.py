"""Where skyscout's shipped data lives: the JSBSim aircraft, the scenarios and the campaigns.

They are package data (skyscout.aircraft, skyscout.scenarios, skyscout.campaigns), found through
importlib.resources, so a checkout with an editable install and an installed wheel read the same
files. Nothing here knows the repository's layout.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

AIRCRAFT = "skyscout"  # the aircraft's folder and file name in JSBSim's aircraft/<name>/<name>.xml layout


def _package_dir(package: str) -> Path:
    return Path(str(resources.files(package)))


def aircraft_root() -> Path:
    """The folder a plain JSBSim user passes to FGFDMExec: it holds aircraft/skyscout/skyscout.xml."""
    return _package_dir("skyscout.aircraft").parent


def aircraft_dir() -> Path:
    """aircraft/skyscout/: skyscout.xml, Engines/, ic_cruise.xml and identified.yaml."""
    return _package_dir("skyscout.aircraft") / AIRCRAFT


def identified_model_path() -> Path:
    """identified.yaml: the thesis's identified linear model as data (the linear surrogate)."""
    return aircraft_dir() / "identified.yaml"


def scenario_dir() -> Path:
    return _package_dir("skyscout.scenarios")


def campaign_dir() -> Path:
    return _package_dir("skyscout.campaigns")


def shipped_scenarios() -> list[Path]:
    """Every shipped scenario file, sorted by name."""
    return sorted(scenario_dir().glob("*.yaml"))


def shipped_campaigns() -> list[Path]:
    """Every shipped campaign file, sorted by name."""
    return sorted(campaign_dir().glob("*.yaml"))


def find_input(name: str, kind: str) -> Path:
    """A scenario or campaign argument as a path: an existing file as given, else a shipped one of
    that name (with or without .yaml). kind: "scenario" or "campaign". An unknown name comes back
    as given, so the reader reports it as a missing file."""
    given = Path(name)
    if given.exists() or given.parent != Path(".") or kind not in ("scenario", "campaign"):
        return given
    folder = scenario_dir() if kind == "scenario" else campaign_dir()
    stem = given.name[:-5] if given.name.endswith(".yaml") else given.name
    shipped = folder / f"{stem}.yaml"
    return shipped if shipped.is_file() else given
