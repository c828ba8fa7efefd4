"""The public Python API: load a scenario, plan it, fly it, run a campaign (docs/api.md).

Thin, documented entry points over the harness; every name takes a path, a shipped name or the
object itself. Frames and units as everywhere in skyscout: local NED at the scenario origin,
SI units and radians, headings clockwise from north.
"""

from __future__ import annotations

from pathlib import Path

from skyscout.sim.campaign.executors import DaskExecutor
from skyscout.sim.campaign.runner import CampaignResult, make_executor
from skyscout.sim.campaign.runner import run_campaign as _run_campaign
from skyscout.sim.config.campaign_spec import Campaign
from skyscout.sim.config.campaign_spec import load_campaign as _load_campaign
from skyscout.sim.config.scenario import Scenario
from skyscout.sim.config.scenario import load_scenario as _load_scenario
from skyscout.sim.core.resources import find_input
from skyscout.sim.flight.fly import FlightResult, fly_scenario
from skyscout.sim.flight.planning import plan_scenario


def load_scenario(scenario: str | Path, overrides: dict | None = None) -> Scenario:
    """A validated Scenario from a file or a shipped name ("map1-heading0"), with optional
    overrides merged in as the YAML would be ({"plant": "linear", "wind": {"speed_mps": 5}}).
    Raises InputError (its .problems are the one-line reports) on bad input."""
    sc = _load_scenario(find_input(str(scenario), "scenario"))
    return sc.with_overrides(overrides) if overrides else sc


def _scenario(scenario: Scenario | str | Path) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def plan(scenario: Scenario | str | Path, algorithm: str | None = None, heuristic: str | None = None):
    """The plan (PlanResult: status, segments, waypoints, length_m, cost, to_document()) from the
    scenario's start to its goal. algorithm: "modified" (default) or "standard"."""
    return plan_scenario(_scenario(scenario), algorithm, heuristic)


def fly(scenario: Scenario | str | Path, plant: str | None = None, seed: int | None = None) -> FlightResult:
    """Plan (mission 4) and fly the scenario closed loop. plant: "jsbsim" or "linear" (default the
    scenario's); seed: the seed of wind, sensors and turbulence (default the scenario's). The
    result holds .metrics (metrics.json), .trajectory (columns by name; .to_pandas()),
    .plan, .passed and .failures (the expect: bands that did not hold)."""
    return fly_scenario(_scenario(scenario), plant=plant, seed=seed)


def load_campaign(campaign: str | Path) -> Campaign:
    """A validated Campaign from a file or a shipped name ("map1-wind")."""
    return _load_campaign(find_input(str(campaign), "campaign"))


def run_campaign(campaign: Campaign | str | Path, out_dir: str | Path, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False) -> CampaignResult:
    """Fly a campaign into out_dir (a new folder, or one to resume) and write its report; returns
    the records and the summary (summary.json). workers: local processes (default the cores);
    scheduler: "tcp://HOST:PORT" of a Dask cluster instead."""
    c = campaign if isinstance(campaign, Campaign) else load_campaign(campaign)
    executor = make_executor(workers, scheduler, c.spec.wall_limit_s)
    try:
        return _run_campaign(c, Path(out_dir), executor, resume=resume)
    finally:
        if isinstance(executor, DaskExecutor):
            executor.close()
