"""skyscout: flight validation for small fixed-wing UAVs.

One import namespace over the repository: skyscout.planner (pure planning), skyscout.gnc (pure
guidance and control), skyscout.sim (the harness: plants, air and sensors, the loop, recordings,
configuration, flights, campaigns, model identification, the command line). The names below are
the public Python API (docs/api.md); they load their modules on first use, so `import skyscout`
stays cheap (the harness imports JSBSim and numba).
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("skyscout")
except PackageNotFoundError:  # run from a checkout that was never installed
    __version__ = "0+unknown"

_API = {
    "load_scenario": "skyscout.api",
    "plan": "skyscout.api",
    "fly": "skyscout.api",
    "load_campaign": "skyscout.api",
    "run_campaign": "skyscout.api",
    "Scenario": "skyscout.sim.config.scenario",
    "Campaign": "skyscout.sim.config.campaign_spec",
    "FlightResult": "skyscout.sim.flight.fly",
    "CampaignResult": "skyscout.sim.campaign.runner",
    "Trajectory": "skyscout.sim.core.trajectory",
    "InputError": "skyscout.sim.config.yamlio",
    "aircraft_root": "skyscout.sim.core.resources",
    "shipped_scenarios": "skyscout.sim.core.resources",
    "shipped_campaigns": "skyscout.sim.core.resources",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    """The public names, each imported from its module when first asked for (PEP 562)."""
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'skyscout' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
