"""Campaign files (YAML): a base scenario, dispersions, run count, master seed and pass criteria.

Validated as strictly as a scenario (unknown keys, wrong types, NaN/inf, bad ranges and duplicate
keys are errors reported as `file:line: key.path: reason (got value)`). Degrees appear only in
the YAML keys (`from_deg`, `heading_offset_deg`); the overrides a run applies to its scenario are
in the scenario's own keys, so a run is "base scenario + overrides + seed" and nothing else.

Per-run seeds come from numpy SeedSequence(master_seed).spawn(n_runs); each dispersed quantity is
drawn from its own stream derived from the run seed and the quantity's name, so run i's draw does
not depend on n_runs, on the other runs, or on which other quantities are dispersed.

Keys (campaigns/map1-wind.yaml is a full example). A number is a constant; a distribution is
{uniform: [low, high]}, {normal: [mean, sigma], clip: [low, high]} or, for names and counts,
{choice: [...], weights: [...]}.
  name, description, base (scenario file, relative to this file), n_runs, master_seed,
  wall_limit_s (per run), worst_n, overrides (scenario keys fixed for every run),
  dispersions.wind: speed_mps, from_deg, turbulence, gusts {count, start_s, length_m,
    amplitude_mps, from_deg}
  dispersions.start: north_offset_m, east_offset_m, heading_offset_deg (added to the base start)
  dispersions.threats: appear_s, ahead_m, lateral_m (each base threats.zones entry)
  dispersions.sensors.profile, dispersions.plant
  criteria.run: statuses, reached_goal, expectations_held, bands {metric: {min, max}}
  criteria.campaign: pass_rate_min, bound (clopper_pearson | wilson | point; wilson_lower is
    the old spelling of wilson), confidence, percentiles [{metric, percentile, min, max}]
"""

from __future__ import annotations

import hashlib
import json
import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, model_validator

from skyscout.sim.config.scenario import METRIC_KEYS, deep_merge, flight_statuses, load_scenario
from skyscout.sim.config.yamlio import InputError, LinedDoc, Problem, load_yaml, problems_from_validation

# The metrics a per-run band or a campaign percentile limit may name: those a scenario's expect:
# may name (sim/config/scenario.py METRIC_KEYS) plus the rest of metrics.json's numbers.
BAND_METRICS = tuple(dict.fromkeys(
    [k for k in METRIC_KEYS if k not in ("status", "reached_goal")]
    + ["wall_time_s", "plan_length_m", "plan_time_s", "replan_switch_count", "replan_loiter_count",
       "replan_fail_count", "threats_entered", "threat_min_clearance_m"]))
FLIGHT_STATUSES = flight_statuses()  # every sim.core.plant STATUS_*, as expect.status takes them


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


Pair = Annotated[list[float], Field(min_length=2, max_length=2)]


# ----- distributions ---------------------------------------------------------------------------
class Uniform(_Strict):
    """uniform: [low, high] (high >= low; equal bounds give a constant)."""

    uniform: Pair

    @model_validator(mode="after")
    def _ordered(self) -> "Uniform":
        lo, hi = self.uniform
        if hi < lo:
            raise ValueError("uniform: [low, high] needs high >= low")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        lo, hi = self.uniform
        return float(rng.uniform(lo, hi))


class Normal(_Strict):
    """normal: [mean, sigma], optionally clipped to clip: [low, high]."""

    normal: Pair
    clip: Pair | None = None

    @model_validator(mode="after")
    def _valid(self) -> "Normal":
        if self.normal[1] < 0:
            raise ValueError("normal: [mean, sigma] needs sigma >= 0")
        if self.clip is not None and self.clip[1] < self.clip[0]:
            raise ValueError("clip: [low, high] needs high >= low")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        x = float(rng.normal(self.normal[0], self.normal[1]))
        if self.clip is not None:
            x = min(max(x, self.clip[0]), self.clip[1])
        return x


class Choice(_Strict):
    """choice: [a, b, ...] with optional weights: [w_a, w_b, ...] (normalised; default equal)."""

    choice: Annotated[list[Any], Field(min_length=1)]
    weights: list[float] | None = None

    @model_validator(mode="after")
    def _weights(self) -> "Choice":
        if self.weights is not None:
            if len(self.weights) != len(self.choice):
                raise ValueError(f"weights has {len(self.weights)} entries, choice has {len(self.choice)}")
            if any(w < 0 for w in self.weights) or sum(self.weights) <= 0:
                raise ValueError("weights must be >= 0 with a positive sum")
        return self

    def draw(self, rng: np.random.Generator) -> Any:
        p = None
        if self.weights is not None:
            w = np.asarray(self.weights, dtype=float)
            p = w / w.sum()
        return self.choice[int(rng.choice(len(self.choice), p=p))]


def _number_tag(v: Any) -> str | None:
    if isinstance(v, Uniform) or (isinstance(v, dict) and "uniform" in v):
        return "<uniform>"
    if isinstance(v, Normal) or (isinstance(v, dict) and "normal" in v):
        return "<normal>"
    return None if isinstance(v, dict) else "<number>"


_DIST_ERROR = dict(custom_error_type="distribution",
                   custom_error_message="expected a number, {uniform: [low, high]} or {normal: [mean, sigma]}")

# A plain number is a constant; a mapping names its distribution. The discriminator picks the
# branch from the input's shape so an error names the one branch meant, not every branch.
Number = Annotated[Annotated[float, Tag("<number>")] | Annotated[Uniform, Tag("<uniform>")]
                   | Annotated[Normal, Tag("<normal>")], Discriminator(_number_tag, **_DIST_ERROR)]


def _choice_tag(v: Any) -> str:
    return "<choice>" if isinstance(v, (dict, Choice)) else "<value>"


def _value_or_choice(value_type: Any, choice_type: type) -> Any:
    return Annotated[Annotated[value_type, Tag("<value>")] | Annotated[choice_type, Tag("<choice>")],
                     Discriminator(_choice_tag)]


def draw_number(dist: Number, rng: np.random.Generator) -> float:
    if isinstance(dist, (int, float)):
        return float(dist)
    return dist.draw(rng)


class NumberChoice(Choice):
    choice: Annotated[list[float], Field(min_length=1)]


class IntChoice(Choice):
    choice: Annotated[list[Annotated[int, Field(ge=0, le=8)]], Field(min_length=1)]


class TurbulenceChoice(Choice):
    choice: Annotated[list[Literal["none", "light", "moderate", "severe"]], Field(min_length=1)]


class ProfileChoice(Choice):
    choice: Annotated[list[Literal["ideal", "fcc"]], Field(min_length=1)]


class PlantChoice(Choice):
    choice: Annotated[list[Literal["jsbsim", "linear"]], Field(min_length=1)]


# ----- dispersions -----------------------------------------------------------------------------
class GustDispersion(_Strict):
    """1-cos gusts: how many per run, and each one's start, length, amplitude and direction."""

    count: _value_or_choice(Annotated[int, Field(ge=0, le=8)], IntChoice) = 1  # type: ignore[valid-type]
    start_s: Number
    length_m: Number
    amplitude_mps: Number
    from_deg: Number = Uniform(uniform=[0.0, 360.0])


class WindDispersion(_Strict):
    speed_mps: Number | None = None  # mean wind speed [m/s]
    from_deg: Number | None = None  # direction the mean wind blows from, clockwise from north
    turbulence: _value_or_choice(Literal["none", "light", "moderate", "severe"], TurbulenceChoice) | None = None  # type: ignore[valid-type]
    gusts: GustDispersion | None = None


class StartDispersion(_Strict):
    """Offsets added to the base scenario's start pose."""

    north_offset_m: Number | None = None
    east_offset_m: Number | None = None
    heading_offset_deg: Number | None = None


class SensorDispersion(_Strict):
    profile: _value_or_choice(Literal["ideal", "fcc"], ProfileChoice) | None = None  # type: ignore[valid-type]


class ThreatDispersion(_Strict):
    """Applied to every zone of the base scenario's threats section (sim.loop.threats)."""

    appear_s: Number | None = None  # when each pop-up zone appears [s]
    ahead_m: Number | None = None  # on_path zones: distance ahead along the plan [m]
    lateral_m: Number | None = None  # on_path zones: offset right of the plan [m]


class Dispersions(_Strict):
    wind: WindDispersion | None = None
    threats: ThreatDispersion | None = None
    start: StartDispersion | None = None
    sensors: SensorDispersion | None = None
    plant: _value_or_choice(Literal["jsbsim", "linear"], PlantChoice) | None = None  # type: ignore[valid-type]


# ----- pass criteria ---------------------------------------------------------------------------
class Band(_Strict):
    min: float | None = None
    max: float | None = None

    @model_validator(mode="after")
    def _some(self) -> "Band":
        if self.min is None and self.max is None:
            raise ValueError("a band needs min, max or both")
        if self.min is not None and self.max is not None and self.max < self.min:
            raise ValueError("max must be >= min")
        return self

    def holds(self, value: float | None) -> bool:
        if value is None or not math.isfinite(value):
            return False
        return (self.min is None or value >= self.min) and (self.max is None or value <= self.max)


RunBands = dict[Literal[BAND_METRICS], Band]  # type: ignore[valid-type]


class RunCriteria(_Strict):
    """What one run must satisfy to count as a pass."""

    statuses: Annotated[list[Literal[FLIGHT_STATUSES]], Field(min_length=1)] = ["ok"]  # type: ignore[valid-type]
    reached_goal: bool = True
    expectations_held: bool = False  # also require the base scenario's own expect: windows
    bands: RunBands = {}


class PercentileLimit(_Strict):
    metric: Literal[BAND_METRICS]  # type: ignore[valid-type]
    percentile: float = Field(ge=0, le=100)
    min: float | None = None
    max: float | None = None

    @model_validator(mode="after")
    def _some(self) -> "PercentileLimit":
        if self.min is None and self.max is None:
            raise ValueError("a percentile limit needs min, max or both")
        return self


# How pass_rate_min is judged: the lower end of the two-sided `confidence` interval of the pass
# rate (so a one-sided (1 + confidence) / 2 lower confidence bound), or the point estimate.
BOUNDS = ("clopper_pearson", "wilson", "point")
BOUND_SYNONYMS = {"wilson_lower": "wilson"}  # the old spelling; shipped campaigns and users' files use it


class CampaignCriteria(_Strict):
    """Campaign-level rates. pass_rate_min is compared with the Clopper-Pearson lower bound by default.

    bound is kept as written (a file saying wilson_lower keeps its config hash); `method` is
    what it means."""

    pass_rate_min: float = Field(0.0, ge=0, le=1)
    bound: Literal[BOUNDS + tuple(BOUND_SYNONYMS)] = "clopper_pearson"  # type: ignore[valid-type]
    confidence: float = Field(0.95, gt=0, lt=1)
    percentiles: list[PercentileLimit] = []

    @property
    def method(self) -> str:
        """The bound's method: clopper_pearson, wilson or point (wilson_lower read as wilson)."""
        return BOUND_SYNONYMS.get(self.bound, self.bound)


class Criteria(_Strict):
    run: RunCriteria = RunCriteria()
    campaign: CampaignCriteria = CampaignCriteria()


class CampaignSpec(_Strict):
    name: str
    description: str = ""
    base: str  # scenario file, relative to the campaign file
    n_runs: int = Field(ge=1, le=1_000_000)
    master_seed: int = Field(ge=0, le=2**63 - 1)
    overrides: dict[str, Any] = {}  # fixed overrides deep-merged into the base for every run
    dispersions: Dispersions = Dispersions()
    criteria: Criteria = Criteria()
    wall_limit_s: float = Field(600.0, gt=0, le=86400)  # per run, wall clock; a run over it is killed
    worst_n: int = Field(10, ge=0, le=1000)


# ----- drawing a run ---------------------------------------------------------------------------
def run_seeds(master_seed: int, n_runs: int) -> list[int]:
    """Per-run seeds: 63-bit integers from SeedSequence(master_seed).spawn(n_runs).

    spawn keys children by index, so run i's seed is the same for any n_runs > i."""
    children = np.random.SeedSequence(master_seed).spawn(n_runs)
    return [int(c.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)) for c in children]


def _stream(run_seed: int, name: str) -> np.random.Generator:
    """The generator for one dispersed quantity of one run (independent of every other one)."""
    return np.random.default_rng(np.random.SeedSequence(run_seed, spawn_key=(zlib.crc32(name.encode()),)))


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def _pick(value, rng_name: str, run_seed: int):
    if isinstance(value, Choice):
        return value.draw(_stream(run_seed, rng_name))
    if isinstance(value, (Uniform, Normal)):
        return value.draw(_stream(run_seed, rng_name))
    return value


def draw_overrides(spec: CampaignSpec, base_raw: dict, run_seed: int) -> dict:
    """The scenario overrides of one run: the fixed overrides, then the drawn dispersions.

    base_raw: the base scenario as Scenario.raw() gives it (start offsets are added to it)."""
    out: dict = json.loads(json.dumps(spec.overrides))  # deep copy of plain data
    d = spec.dispersions
    if d.wind is not None:
        wind: dict = {}
        w = d.wind
        if w.speed_mps is not None:
            wind["speed_mps"] = max(0.0, float(_pick(w.speed_mps, "wind.speed_mps", run_seed)))
        if w.from_deg is not None:
            wind["from_deg"] = float(_pick(w.from_deg, "wind.from_deg", run_seed)) % 360.0
        if w.turbulence is not None:
            wind["turbulence"] = _pick(w.turbulence, "wind.turbulence", run_seed)
        if w.gusts is not None:
            g = w.gusts
            rng = _stream(run_seed, "wind.gusts")
            count = g.count if isinstance(g.count, int) else int(g.count.draw(rng))
            wind["gusts"] = [
                {"start_s": max(0.0, draw_number(g.start_s, rng)),
                 "length_m": max(1e-3, draw_number(g.length_m, rng)),
                 "amplitude_mps": draw_number(g.amplitude_mps, rng),
                 "from_deg": draw_number(g.from_deg, rng) % 360.0}
                for _ in range(count)]
        out["wind"] = deep_merge(out.get("wind", {}), wind)
    if d.start is not None:
        s = d.start
        base_start = deep_merge(base_raw.get("start", {}), out.get("start", {}))
        start: dict = {}
        if s.north_offset_m is not None or s.east_offset_m is not None:
            dn = float(_pick(s.north_offset_m, "start.north_offset_m", run_seed) or 0.0)
            de = float(_pick(s.east_offset_m, "start.east_offset_m", run_seed) or 0.0)
            n0, e0 = base_start["pos_ne_m"]
            start["pos_ne_m"] = [float(n0) + dn, float(e0) + de]
        if s.heading_offset_deg is not None:
            dh = float(_pick(s.heading_offset_deg, "start.heading_offset_deg", run_seed))
            start["heading_deg"] = _wrap_deg(float(base_start["heading_deg"]) + dh)
        out["start"] = deep_merge(out.get("start", {}), start)
    if d.sensors is not None and d.sensors.profile is not None:
        out["sensors"] = deep_merge(out.get("sensors", {}),
                                    {"profile": _pick(d.sensors.profile, "sensors.profile", run_seed)})
    if d.plant is not None:
        out["plant"] = _pick(d.plant, "plant", run_seed)
    if d.threats is not None and base_raw.get("threats"):
        th = deep_merge(base_raw["threats"], out.get("threats", {}))
        zones = []
        for k, z in enumerate(th.get("zones", [])):
            z = json.loads(json.dumps(z))
            if d.threats.appear_s is not None:
                z["appear_s"] = max(0.0, float(_pick(d.threats.appear_s, f"threats.{k}.appear_s", run_seed)))
            for key in ("ahead_m", "lateral_m"):
                dist = getattr(d.threats, key)
                if dist is not None and z.get("on_path") is not None:
                    v = float(_pick(dist, f"threats.{k}.{key}", run_seed))
                    z["on_path"][key] = max(1e-3, v) if key == "ahead_m" else v
            zones.append(z)
        out["threats"] = {**th, "zones": zones}
    return out


# ----- loading ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Campaign:
    """A validated campaign: the spec, the base scenario's data and where they came from."""

    spec: CampaignSpec
    source: str
    base_path: Path
    base_raw: dict  # the base scenario as validated (Scenario.raw()), stored in the manifest

    def seeds(self) -> list[int]:
        return run_seeds(self.spec.master_seed, self.spec.n_runs)

    def config_hash(self) -> str:
        """sha256 of the campaign spec and the base scenario data: what makes runs comparable."""
        blob = json.dumps({"campaign": self.spec.model_dump(mode="json"), "base": _plain(self.base_raw)},
                          sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()


def _plain(x: Any) -> Any:
    return json.loads(json.dumps(x, default=lambda o: o.item() if hasattr(o, "item") else str(o)))


def campaign_from_doc(doc: LinedDoc, path: Path) -> Campaign:

    data = doc.data
    if not isinstance(data, dict):
        raise InputError([Problem(doc.source, 1, "", "a campaign file is a mapping of sections",
                                  type(data).__name__, True)])
    try:
        spec = CampaignSpec.model_validate(data)
    except ValidationError as exc:
        raise InputError(problems_from_validation(doc, exc)) from None
    base_path = (path.parent / spec.base).resolve()
    if not base_path.is_file():
        raise InputError([doc.problem(("base",), "no such scenario file (paths are relative to the campaign file)",
                                      spec.base, True)])
    base = load_scenario(base_path)  # its own problems carry its own file:line
    if spec.overrides:
        try:
            base.with_overrides(spec.overrides, source=f"{doc.source} overrides")
        except InputError as exc:
            raise InputError([doc.problem(("overrides",), f"makes the base scenario invalid: {p.path}: {p.reason}",
                                          p.value, p.has_value) for p in exc.problems]) from None
    campaign = Campaign(spec, doc.source, base_path, base.raw())
    t = spec.dispersions.threats
    if t is not None:
        zones = ((deep_merge(campaign.base_raw.get("threats") or {},
                             spec.overrides.get("threats", {}))).get("zones") or [])
        if not zones:
            raise InputError([doc.problem(("dispersions", "threats"),
                                          "the base scenario has no threats.zones to disperse")])
        if any(getattr(t, k) is not None for k in ("ahead_m", "lateral_m")) and \
                not any(z.get("on_path") is not None for z in zones):
            raise InputError([doc.problem(("dispersions", "threats"), "ahead_m and lateral_m apply to "
                                          "on_path zones and the base scenario has none")])
    # A dispersion the base scenario has no key for would fail every run: say so now, at load.
    seed0 = run_seeds(spec.master_seed, 1)[0]
    try:
        base.with_overrides(draw_overrides(spec, campaign.base_raw, seed0), source=f"{doc.source} run 0")
    except InputError as exc:
        structural = [p for p in exc.problems if p.reason in ("unknown key", "required key is missing")
                      or "Input should be" in p.reason]
        if structural:
            raise InputError([doc.problem(("dispersions",), f"run 0's draw does not fit the base scenario: "
                                          f"{p.path}: {p.reason}", p.value, p.has_value) for p in structural]) from None
    return campaign


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file and its base scenario. Raises InputError (every problem)."""
    path = Path(path)
    return campaign_from_doc(load_yaml(path), path)
