"""Scenario files (YAML) validated strictly into a frozen Scenario.

Keys carry their units (`_m`, `_mps`, `_s`; `_deg` only here, at the human-facing edge, converted
once to radians when the domain objects are built). Frames: local NED at `origin`, positions as
[north, east]; headings clockwise from north. Unknown keys, wrong types, NaN/inf, out-of-range
values and duplicate keys are errors reported as `file:line: key.path: reason (got value)`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import numpy as np_
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    create_model,
    model_validator,
)

from skyscout.gnc import uplink
from skyscout.gnc.autopilot import LONGITUDINAL_LAWS, AutopilotGains
from skyscout.gnc.frames import ZeroLlh
from skyscout.gnc.guidance import GuidanceParams
from skyscout.gnc.missions import OnboardConfig
from skyscout.planner import tables
from skyscout.planner.astar import plan
from skyscout.planner.map import CircleZone, NoFlyMap, PolygonZone
from skyscout.planner.path import PlannerParams, Pose2D
from skyscout.planner.replan import ReplanParams
from skyscout.planner.wind import WindPlan, air_heading_rad, ground_turn_radius_m, plan_in_wind, wind_from
from skyscout.sim.config.yamlio import (
    SEED_MAX,
    InputError,
    LinedDoc,
    Problem,
    load_yaml,
    name_problem,
    path_str,
    problems_from_validation,
)
from skyscout.sim.core import plant as plant_statuses
from skyscout.sim.core import resources
from skyscout.sim.core.plant import InitialCondition
from skyscout.sim.core.resources import shipped_scenarios  # noqa: F401  (re-exported)
from skyscout.sim.core.trajectory import COLUMNS
from skyscout.sim.environment.sensors import SensorParams
from skyscout.sim.environment.wind import GustParams, WindField, WindParams
from skyscout.sim.loop.metrics import SERIES_NAMES, Band, min_clearance_m
from skyscout.sim.loop.threats import OnPath, Threat, ThreatSetup

DEG = math.pi / 180.0
SCENARIO_DIR = resources.scenario_dir()


# The planner allocates per lattice cell (a point of the grid_m lattice over the extent, times
# planner.heading_bins): the shipped maps use 62,424 cells; this cap keeps a plan within a few
# hundred MB (a 10 km x 10 km map at grid_m 25 and 24 bins is 3.9 million).
MAX_LATTICE_CELLS = 5_000_000


def _safe_name(name: str) -> str:
    reason = name_problem(name)
    if reason is not None:
        raise ValueError(reason)
    return name


# A scenario's or campaign's name: one safe file-name component (it names out/<name>)
SafeName = Annotated[str, AfterValidator(_safe_name)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]


class OriginSpec(_Strict):
    lat_deg: float = Field(37.20, ge=-90, le=90)
    lon_deg: float = Field(126.83, ge=-180, le=180)
    alt_m: float = Field(0.0, ge=-500, le=9000)  # height of the origin above mean sea level


class CircleSpec(_Strict):
    center_ne_m: Vec2
    radius_m: float = Field(gt=0, le=1e5)


class ZoneSpec(_Strict):
    name: str | None = None
    polygon_ne_m: list[Vec2] | None = None
    circle: CircleSpec | None = None

    @model_validator(mode="after")
    def _one_shape(self) -> "ZoneSpec":
        if (self.polygon_ne_m is None) == (self.circle is None):
            raise ValueError("a zone has exactly one of polygon_ne_m or circle")
        return self


class MapSpec(_Strict):
    extent_ne_m: Annotated[list[Vec2], Field(min_length=2, max_length=2)]
    no_fly: list[ZoneSpec] = []
    terrain_alt_m: float = Field(0.0, ge=-100, le=5000)  # flat ground height above the origin

    @model_validator(mode="after")
    def _extent_ordered(self) -> "MapSpec":
        (n0, e0), (n1, e1) = self.extent_ne_m
        if not (n1 > n0 and e1 > e0):
            raise ValueError("extent_ne_m must be [[north_min, east_min], [north_max, east_max]] with max > min")
        return self


class StartSpec(_Strict):
    pos_ne_m: Vec2
    alt_m: float = Field(gt=0, le=5000)  # above the origin
    heading_deg: float = Field(ge=-360, le=360)
    airspeed_mps: float = Field(13.0, ge=8, le=30)


class GoalSpec(_Strict):
    pos_ne_m: Vec2
    heading_deg: float | None = Field(None, ge=-360, le=360)


class PlannerSpec(_Strict):
    grid_m: float = Field(20.0, gt=0, le=500)  # D_g
    search_radius_m: float = Field(60.0, gt=0, le=2000)  # R_l
    min_turn_radius_m: float = Field(60.0, gt=0, le=2000)  # R_m
    heading_bins: int = Field(24, ge=4, le=360)
    k_phi_m_per_rad: float = Field(50.0, ge=0, le=1e4)
    margin_m: float = Field(15.0, ge=0, le=500)
    time_limit_s: float = Field(1.0, gt=0, le=120)
    heuristic: Literal["thesis", "euclidean", "dubins"] = "dubins"
    shortcut: bool = True
    start_fan_m: float = Field(100.0, ge=0, le=1000)  # min-radius turn + straight from the start (0: off)
    algorithm: Literal["modified", "standard"] = "modified"
    wind_aware: Literal["none", "radius", "trochoid"] = "none"  # plan for the known mean wind (planner.wind)
    wind_bank_deg: float = Field(20.0, gt=0, le=60)  # bank wind-aware turns may need (guidance limit less room)


class GustSpec(_Strict):
    start_s: float = Field(ge=0, le=7200)
    length_m: float = Field(gt=0, le=5000)  # of air path flown through
    amplitude_mps: float = Field(ge=-30, le=30)  # peak horizontal speed
    from_deg: float = Field(0.0, ge=-360, le=360)  # direction the gust blows FROM
    vertical_mps: float = Field(0.0, ge=-20, le=20)  # peak vertical part, + = updraft


class WindSpec(_Strict):
    """Mean wind, Dryden turbulence (MIL-F-8785C, height above ground), 1-cos gusts."""

    speed_mps: float = Field(0.0, ge=0, le=30)  # mean wind at ref_height_m
    from_deg: float = Field(0.0, ge=-360, le=360)  # direction it blows FROM, clockwise from north
    profile: Literal["constant", "log"] = "constant"
    ref_height_m: float = Field(6.096, gt=0, le=500)  # 20 ft
    roughness_m: float = Field(0.03, gt=0, le=2)  # z0 of the log law
    turbulence: Literal["none", "light", "moderate", "severe"] = "none"
    w20_mps: float | None = Field(None, ge=0, le=40)  # overrides the level's W20
    model: Literal["project", "jsbsim"] = "project"  # jsbsim = JSBSim's own Milspec (JSBSim plant only)
    gusts: list[GustSpec] = []
    rotational: bool = True  # p, q, r of the air (MIL-F-8785C rotational turbulence)

    def params(self):

        gusts = tuple(GustParams(g.start_s, g.length_m, g.amplitude_mps, _wrap(g.from_deg * DEG), g.vertical_mps)
                      for g in self.gusts)
        return WindParams(speed_mps=self.speed_mps, from_rad=_wrap(self.from_deg * DEG), profile=self.profile,
                          ref_height_m=self.ref_height_m, roughness_m=self.roughness_m,
                          turbulence=self.turbulence, w20_mps=self.w20_mps, model=self.model, gusts=gusts,
                          rotational=self.rotational)


class SensorsSpec(_Strict):
    """`profile` (ideal = truth, fcc = the thesis FCC hardware) plus per-sensor overrides."""

    profile: Literal["ideal", "fcc"] = "ideal"
    gps: dict[str, float | bool | None] = {}
    gyro: dict[str, float | bool | None] = {}
    accel: dict[str, float | bool | None] = {}
    ahrs: dict[str, float | bool | None] = {}
    baro: dict[str, float | bool | None] = {}
    airspeed: dict[str, float | bool | None] = {}
    vanes: dict[str, float | bool | None] = {}

    def overrides(self) -> dict:
        names = ("gps", "gyro", "accel", "ahrs", "baro", "airspeed", "vanes")
        return {n: dict(getattr(self, n)) for n in names if getattr(self, n)}

    def params(self):

        return SensorParams.from_profile(self.profile, self.overrides())


def _onboard_defaults():

    return OnboardConfig()


_OB = _onboard_defaults()


class MissionSpec(_Strict):
    """The onboard configuration at take-off (the uplink fields of thesis Table 4.2).

    Defaults are gnc.missions.OnboardConfig's (the tuned onboard defaults), in YAML units."""

    number: int = Field(4, ge=0, le=4)  # 0 manual, 1 bank hold, 2 line north, 3 loiter, 4 A* path
    target_height_m: float | None = Field(None, ge=10, le=3000)  # default: start.alt_m
    cruise_airspeed_mps: float | None = Field(None, ge=5, le=40)  # default: start.airspeed_mps
    target_phi_deg: float = Field(round(_OB.target_phi_rad / DEG, 9), ge=-60, le=60)  # mission 1 (+ = right)
    loiter_radius_m: float = Field(_OB.loiter_r_m, ge=-5000, le=5000)  # missions 3/4; sign = direction (+ clockwise)
    guidance_l_m: float = Field(_OB.guidance_l_m, ge=5, le=500)  # L of eq 2.2 (thesis flight tests: 50)
    rudder_trim_deg: float = Field(round(_OB.rudder_trim_rad / DEG, 9), ge=-15, le=15)
    beta_gain: float = Field(_OB.beta_gain, ge=0, le=10)  # eq 2.12
    vel_kp: float = Field(_OB.vel_kp, ge=0, le=2)  # throttle per m/s (eq 2.6)
    vel_ki: float = Field(_OB.vel_ki, ge=0, le=2)  # throttle per m

    @model_validator(mode="after")
    def _loiter_radius(self) -> "MissionSpec":
        if abs(self.loiter_radius_m) < 10.0:
            raise ValueError("mission.loiter_radius_m: |radius| must be at least 10 m (sign = direction)")
        return self


class OnPathSpec(_Strict):
    ahead_m: float = Field(gt=0, le=1e5)  # centre this far ahead along the plan flown when it appears
    radius_m: float = Field(gt=0, le=1e4)
    lateral_m: float = Field(0.0, ge=-1e4, le=1e4)  # + = right of the plan's heading


class ThreatZoneSpec(_Strict):
    """A pop-up zone: exactly one of polygon_ne_m, circle, on_path."""

    name: str | None = None
    polygon_ne_m: list[Vec2] | None = None
    circle: CircleSpec | None = None
    on_path: OnPathSpec | None = None
    appear_s: float = Field(0.0, ge=0, le=7200)  # exists (and is known) from this time
    detect_range_m: float | None = Field(None, gt=0, le=1e5)  # known only within this range of it

    @model_validator(mode="after")
    def _one_shape(self) -> "ThreatZoneSpec":
        if sum(x is not None for x in (self.polygon_ne_m, self.circle, self.on_path)) != 1:
            raise ValueError("a threat has exactly one of polygon_ne_m, circle or on_path")
        return self


class ReplanSpec(_Strict):
    budget_s: float = Field(0.1, gt=0, le=10)  # hard wall-time budget of one replan
    commit_margin_m: float = Field(10.0, ge=0, le=1000)  # committed point: speed * budget + L + this ahead
    min_gain_m: float = Field(20.0, ge=0, le=1e4)  # hysteresis: a clear plan is replaced only by one
    min_gain_frac: float = Field(0.05, ge=0, le=1)  #   cheaper by max(min_gain_m, min_gain_frac * cost)
    loiter_radius_m: float | None = Field(None, gt=0, le=2000)  # fallback loiter (default planner R_m)
    retry_s: float = Field(1.0, gt=0, le=60)  # a failed replan is retried this often
    # The simulated search is limited by work (expansions), not the wall clock, so flights and
    # campaign replays are bit-identical on a loaded machine; 200 expansions fit 0.1 s on this
    # class of CPU (benchmarks/replan.py measures the wall time against budget_s).
    budget_expansions: int | None = Field(200, ge=1, le=10**6)


class ThreatsSpec(_Strict):
    zones: list[ThreatZoneSpec] = []
    replan: ReplanSpec = ReplanSpec()


class UplinkSpec(_Strict):
    """A packet the ground station sends at t_s: the fields as `skyscout uplink encode` takes them."""

    t_s: float = Field(ge=0, le=7200)
    fields: dict[str, float | int] = {}


class BandSpec(_Strict):
    min: float | None = None
    max: float | None = None
    after_s: float = Field(0.0, ge=0)
    until_s: float | None = Field(None, ge=0)


# Physical bounds of the guidance and autopilot fields, in YAML units: (low, low_open, high, why).
# A field not listed (one added to gnc since) keeps the generic [0, 1e4].
_GAIN_BOUNDS = {
    # guidance (gnc.guidance.GuidanceParams)
    "k_gamma_radpm": (0.0, True, 1.0, "1 rad/m would command the gamma limit for 0.25 m of height error"),
    "gamma_limit_deg": (0.0, True, 30.0, "a small UAV's climb beyond 30 deg stalls it"),
    "descent_limit_deg": (0.0, True, 30.0, "a small UAV's descent beyond 30 deg overspeeds it"),
    "bank_limit_deg": (0.0, True, 60.0, "a steady 60 deg bank is 2 g, the airframe's structural limit"),
    "g_mps2": (9.7, False, 9.9, "gravity at the Earth's surface is 9.78-9.83 m/s^2"),
    "min_groundspeed_mps": (0.0, True, 20.0, "a floor for the L1 law's ground velocity, below cruise speed"),
    "loiter_damping": (0.1, False, 2.0, "a damping ratio: below 0.1 the loiter rings, above 2 it crawls"),
    "turn_adapt_frac": (0.0, False, 0.5, "a fraction of the Routh stability bound of the L1 loop"),
    "turn_adapt_band_m": (0.0, False, 1000.0, "a cross-track band, within the map"),
    "turn_adapt_limit": (0.0, False, 0.5, "a fraction of V^2/R: more is not a turn-efficiency error"),
    "l1_speed_ratio_min": (0.0, True, 1.0, "a lower limit of Vg / V_cruise"),
    "l1_speed_ratio_max": (1.0, False, 5.0, "an upper limit of Vg / V_cruise: a 5x tailwind is not flyable"),
    "gps_latency_s": (0.0, False, 2.0, "a GPS receiver's latency is at most ~1 s"),
    # autopilot (gnc.autopilot.AutopilotGains)
    "speed_kp_norm_per_mps": (0.0, False, 2.0, "throttle per m/s: 2 is full throttle for 0.5 m/s"),
    "speed_ki_norm_per_m": (0.0, False, 2.0, "throttle per m of integrated speed error"),
    "pitch_kp": (0.0, False, 10.0, "rad of elevator per rad: 10 saturates the elevator at 2 deg of error"),
    "pitch_ki_1ps": (0.0, False, 10.0, "an integral gain faster than the 50 Hz loop can hold"),
    "pitch_kd_s": (0.0, False, 2.0, "a damping gain on q; more amplifies gyro noise past the surface limit"),
    "bank_kp": (0.0, False, 10.0, "rad of aileron per rad: 10 saturates the aileron at 2 deg of error"),
    "bank_ki_1ps": (0.0, False, 10.0, "an integral gain faster than the 50 Hz loop can hold"),
    "bank_kd_s": (0.0, False, 2.0, "a damping gain on p; more amplifies gyro noise past the surface limit"),
    "beta_kp": (0.0, False, 10.0, "rad of rudder per rad of sideslip (the uplink's beta gain is 0..10)"),
    "yaw_kp_s": (0.0, False, 2.0, "rad of rudder per rad/s of yaw rate: 2 saturates the rudder at 10 deg/s"),
    "rudder_ff_m": (0.0, False, 50.0, "the steady turn's rudder x V per yaw rate: 50 m is 10x this airframe's"),
    "beta_ff_m": (0.0, False, 10.0, "the steady turn's sideslip x V per yaw rate: 10 m is 20x this airframe's"),
    "elevator_ff_m": (0.0, False, 50.0, "the turn's elevator x V per pitch rate: 50 m is 8x this airframe's"),
    "tecs_h_gain_1ps": (0.0, True, 10.0, "climb rate per m of height error: 10 1/s is faster than the pitch loop"),
    "tecs_v_gain_1ps": (0.0, True, 10.0, "acceleration per m/s of speed error: 10 1/s is faster than the engine"),
    "tecs_vdot_limit_mps2": (0.0, True, 10.0, "1 g of demanded acceleration is beyond this airframe's thrust"),
    "tecs_thr_ff_per_mps": (0.0, False, 2.0, "throttle per m/s of energy rate: 2 is full throttle for 0.5 m/s"),
    "tecs_thr_kp_per_mps": (0.0, False, 2.0, "throttle per m/s of energy-rate error: 2 is full throttle for 0.5 m/s"),
    "tecs_thr_ki_per_m": (0.0, False, 2.0, "throttle per m of integrated energy-rate error"),
    "tecs_int_limit_m": (0.0, False, 1000.0, "an integrated energy-rate error in m"),
    "tecs_seb_kp": (0.0, False, 20.0, "a damping ratio of the energy balance rate; 20 amplifies vane noise"),
    "tecs_vdot_tau_s": (0.0, False, 5.0, "a filter time constant: 5 s is slower than the phugoid"),
    "aileron_limit_deg": (0.0, True, 45.0, "a control surface deflects at most ~45 deg"),
    "elevator_limit_deg": (0.0, True, 45.0, "a control surface deflects at most ~45 deg"),
    "rudder_limit_deg": (0.0, True, 45.0, "a control surface deflects at most ~45 deg"),
    "speed_int_limit_m": (0.0, False, 1000.0, "an integrated speed error of m/s x s"),
    "pitch_int_limit_rad_s": (0.0, False, 10.0, "an integrated pitch error of rad x s"),
    "bank_int_limit_rad_s": (0.0, False, 10.0, "an integrated bank error of rad x s"),
    "bank_int_band_deg": (0.0, False, 90.0, "a band of bank error, at most a quarter turn"),
}


def _bounded(key: str):
    lo, lo_open, hi, why = _GAIN_BOUNDS.get(key, (0.0, False, 1e4, "the generic range of a gain"))

    def check(x: float) -> float:
        if not ((x > lo if lo_open else x >= lo) and x <= hi):
            raise ValueError(f"must be in {'(' if lo_open else '['}{lo:g}, {hi:g}]: {why}")
        return x
    return AfterValidator(check)


def _expect_kind(value: Any) -> str:
    if isinstance(value, (dict, BandSpec)):
        return "<band>"
    return "<bool>" if isinstance(value, bool) else "<str>" if isinstance(value, str) else "<other>"


def _not_an_expectation(value: Any) -> Any:
    raise ValueError("must be a band {min, max, after_s, until_s}, true or false (reached_goal) or a status name")


# One branch per kind of value, so a wrong value is one problem, not one per union member (the
# "<...>" tags are left out of the reported key path)
ExpectValue = Annotated[
    Annotated[BandSpec, Tag("<band>")] | Annotated[bool, Tag("<bool>")] | Annotated[str, Tag("<str>")]
    | Annotated[Any, AfterValidator(_not_an_expectation), Tag("<other>")],
    Discriminator(_expect_kind)]


_CHOICES = {"longitudinal": LONGITUDINAL_LAWS}  # string fields of the gains dataclasses and their choices


def _gains_model(dc_type, name: str):
    """A strict pydantic model mirroring a frozen gains dataclass: `_rad` fields become `_deg`,
    each number within its physical bounds (_GAIN_BOUNDS)."""

    fields = {}
    for f in dataclasses.fields(dc_type):
        key, default = f.name, f.default
        if key.endswith("_rad"):
            key, default = key[:-4] + "_deg", default / DEG
        if isinstance(default, bool):
            fields[key] = (bool, Field(default))
        elif isinstance(default, str):  # a choice of law: the dataclass names its choices (e.g. LONGITUDINAL_LAWS)
            fields[key] = (Literal[_CHOICES[key]], Field(default))
        else:
            fields[key] = (Annotated[float, _bounded(key)], Field(default))
    return create_model(name, __base__=_Strict, **fields)


def _to_dataclass(dc_type, spec: BaseModel):
    kw = {}
    for key, value in spec.model_dump().items():
        if key.endswith("_deg"):
            kw[key[:-4] + "_rad"] = value * DEG
        else:
            kw[key] = value
    return dc_type(**kw)


def _gnc_models():

    return _gains_model(GuidanceParams, "GuidanceSpec"), _gains_model(AutopilotGains, "AutopilotSpec")


GuidanceSpec, AutopilotSpec = _gnc_models()


class ScenarioSpec(_Strict):
    """The whole file. Sections not listed here are errors (unknown keys)."""

    name: SafeName
    description: str = ""
    origin: OriginSpec = OriginSpec()
    map: MapSpec
    start: StartSpec
    goal: GoalSpec | None = None
    planner: PlannerSpec = PlannerSpec()
    plant: Literal["jsbsim", "linear"] = "jsbsim"
    # the linear surrogate's sideslip equation (sim.plants.linear.plant): the fitted rigid body's, or the
    # thesis's identified one (unphysical: kept for comparison with the thesis)
    linear_sideslip_row: Literal["physical", "identified"] = "physical"
    wind: WindSpec = WindSpec()
    sensors: SensorsSpec = SensorsSpec()
    mission: MissionSpec = MissionSpec()
    guidance: GuidanceSpec = GuidanceSpec()
    autopilot: AutopilotSpec = AutopilotSpec()
    uplink: list[UplinkSpec] = []
    threats: ThreatsSpec | None = None  # pop-up zones and in-flight replanning (sim.loop.threats)
    expect: dict[str, ExpectValue] = {}
    duration_s: float = Field(120.0, gt=0, le=7200)
    seed: int = Field(0, ge=0, le=SEED_MAX)


METRIC_KEYS = ("status", "reached_goal", "xte_rms_m", "xte_max_m", "xte_p95_m", "min_clearance_m", "alt_err_rms_m",
               "alt_err_max_m", "airspeed_err_rms_mps", "bank_saturation_frac", "flight_time_s", "realtime_factor",
               "bank_err_after_5s_max_deg", "radius_err_rms_m", "replan_count", "replan_time_p50_s",
               "replan_time_max_s")


class Scenario:
    """A validated scenario: the spec plus the domain objects the planner, GNC and plants take."""

    def __init__(self, spec: ScenarioSpec, source: str = "<scenario>", doc: LinedDoc | None = None):
        self.spec = spec
        self.source = source
        self._doc = doc

    # ----- domain objects (converted once: degrees -> radians) -----
    @property
    def name(self) -> str:
        return self.spec.name

    def world(self):

        zones = []
        for z in self.spec.map.no_fly:
            if z.polygon_ne_m is not None:
                zones.append(PolygonZone(np.asarray(z.polygon_ne_m, dtype=float)))
            else:
                zones.append(CircleZone(np.asarray(z.circle.center_ne_m, dtype=float), float(z.circle.radius_m)))
        return NoFlyMap(np.asarray(self.spec.map.extent_ne_m, dtype=float), tuple(zones))

    def planner_params(self, **override):

        p = self.spec.planner
        kw = dict(grid_m=p.grid_m, search_radius_m=p.search_radius_m, min_turn_radius_m=p.min_turn_radius_m,
                  heading_bins=p.heading_bins, k_phi_m_per_rad=p.k_phi_m_per_rad, margin_m=p.margin_m,
                  time_limit_s=p.time_limit_s, airspeed_mps=self.spec.start.airspeed_mps,
                  heuristic=p.heuristic, shortcut=p.shortcut, start_fan_m=p.start_fan_m)
        kw.update(override)
        return PlannerParams(**kw)

    def wind_plan(self):
        """skyscout.planner.wind.WindPlan: the mean wind at the start height (the known wind) and the mode."""

        w, p = self.spec.wind, self.spec.planner
        field = WindField(w.params(), np_.random.default_rng(0), 0.02)  # only its mean profile is used
        speed = field.mean_speed_mps(self.spec.start.alt_m - self.spec.map.terrain_alt_m)
        # lead-in: guidance needs about its look-ahead L of straight to settle on a bank from wings level
        return WindPlan(wind_from(speed, _wrap(w.from_deg * DEG)), p.wind_aware, p.wind_bank_deg * DEG,
                        self.spec.mission.guidance_l_m)

    def planner_fn(self):
        """plan(world, start, goal, heading, params) -> PlanResult as the scenario plans (wind-aware or not)."""


        if self.spec.planner.wind_aware == "none":
            return plan
        return functools.partial(plan_in_wind, wind=self.wind_plan())

    def _lookahead_m(self) -> float:
        """Guidance's L at the highest ground speed the mean wind gives (L is scheduled with
        ground speed in flight), so a replan's committed point stays beyond the target point."""
        gp = self.guidance_params()
        l_m = self.spec.mission.guidance_l_m
        if not gp.l1_speed_schedule:
            return l_m
        va = self.spec.start.airspeed_mps
        ratio = (va + math.hypot(*self.mean_wind_ned_mps()[:2])) / va
        return l_m * min(max(ratio, gp.l1_speed_ratio_min), gp.l1_speed_ratio_max)

    def threat_setup(self, planner=None):
        """The sim.loop.threats.ThreatSetup of the threats section (None without one)."""

        t = self.spec.threats
        if t is None or self.spec.goal is None:
            return None
        threats = []
        for i, z in enumerate(t.zones):
            zone = on_path = None
            if z.polygon_ne_m is not None:
                zone = PolygonZone(np.asarray(z.polygon_ne_m, dtype=float))
            elif z.circle is not None:
                zone = CircleZone(np.asarray(z.circle.center_ne_m, dtype=float), float(z.circle.radius_m))
            else:
                on_path = OnPath(z.on_path.ahead_m, z.on_path.radius_m, z.on_path.lateral_m)
            threats.append(Threat(z.name or f"threat{i}", zone, on_path, z.appear_s, z.detect_range_m))
        r = t.replan
        turn_r = None  # in a known wind, detours and loiters turn at the wind-aware ground radius
        if self.spec.planner.wind_aware != "none":

            wp = self.wind_plan()
            turn_r = max(self.spec.planner.min_turn_radius_m, ground_turn_radius_m(
                self.spec.start.airspeed_mps, float(np.hypot(*wp.wind_ne_mps)), wp.bank_rad))
        rp = ReplanParams(budget_s=r.budget_s, commit_margin_m=r.commit_margin_m, min_gain_m=r.min_gain_m,
                          lookahead_m=self._lookahead_m(),
                          min_gain_frac=r.min_gain_frac,
                          loiter_radius_m=r.loiter_radius_m if r.loiter_radius_m is not None else turn_r,
                          retry_s=r.retry_s, repair_radius_m=turn_r,
                          budget_expansions=r.budget_expansions)
        return ThreatSetup(tuple(threats), self.world(), self.goal_ne_m(), self.goal_heading_rad(),
                           self.planner_params(), rp, planner if planner is not None else self.planner_fn())

    def start_pose(self):

        s = self.spec.start
        return Pose2D(np.asarray(s.pos_ne_m, dtype=float), _wrap(s.heading_deg * DEG), 0.0)

    def goal_ne_m(self) -> np.ndarray | None:
        return None if self.spec.goal is None else np.asarray(self.spec.goal.pos_ne_m, dtype=float)

    def zero_llh(self) -> ZeroLlh:
        """The origin of the local NED frame as geography (origin.lat_deg, lon_deg, alt_m MSL)."""
        o = self.spec.origin
        return ZeroLlh(o.lat_deg, o.lon_deg, o.alt_m)

    def goal_heading_rad(self) -> float | None:
        g = self.spec.goal
        return None if g is None or g.heading_deg is None else _wrap(g.heading_deg * DEG)

    def initial_condition(self):
        """The start: start.heading_deg is the ground course the aircraft is established on (the
        direction the plan starts in); in a mean wind its heading is crabbed into the wind."""

        s, o = self.spec.start, self.spec.origin
        course = _wrap(s.heading_deg * DEG)
        wn, we, _ = self.mean_wind_ned_mps()
        cross = -wn * math.sin(course) + we * math.cos(course)  # wind component to the right of the course
        if abs(cross) >= s.airspeed_mps:
            raise InputError([self.problem(("wind", "speed_mps"), "the crosswind at the start exceeds "
                                           "start.airspeed_mps: the aircraft cannot hold the start course",
                                           self.spec.wind.speed_mps, True)])

        heading = _wrap(air_heading_rad(course, s.airspeed_mps, (wn, we)))
        return InitialCondition(pos_ne_m=(float(s.pos_ne_m[0]), float(s.pos_ne_m[1])), alt_m=float(s.alt_m),
                                heading_rad=heading, airspeed_mps=float(s.airspeed_mps),
                                origin_lat_deg=o.lat_deg, origin_lon_deg=o.lon_deg, origin_alt_m=o.alt_m,
                                terrain_alt_m=self.spec.map.terrain_alt_m, wind_ned_mps=self.mean_wind_ned_mps())

    def mean_wind_ned_mps(self) -> tuple[float, float, float]:
        """The mean wind at the start height (air-mass velocity, NED): what the plants trim in."""
        w = self.spec.wind
        if w.speed_mps == 0.0:
            return (0.0, 0.0, 0.0)

        field = WindField(w.params(), np.random.default_rng(0), 0.02)  # only its mean profile is used
        speed = field.mean_speed_mps(self.spec.start.alt_m - self.spec.map.terrain_alt_m)
        toward = w.from_deg * DEG + math.pi
        return (speed * math.cos(toward), speed * math.sin(toward), 0.0)

    def raw(self) -> dict:
        """The validated input as plain data (for campaigns and manifests)."""
        return self.spec.model_dump(mode="python", exclude_unset=False)

    def with_overrides(self, overrides: dict, source: str | None = None) -> "Scenario":
        """A new Scenario: overrides deep-merged into this one's data, validated again."""
        data = deep_merge(self.raw(), overrides)
        return scenario_from_dict(data, source or f"{self.source} (+overrides)")

    def guidance_params(self):
        """GuidanceParams; unless the file sets guidance.gps_latency_s, the FCC is told the GPS
        latency of the sensors it flies with (0 for ideal sensors)."""


        gp = _to_dataclass(GuidanceParams, self.spec.guidance)
        if "gps_latency_s" not in self.spec.guidance.model_fields_set:
            sp = self.spec.sensors.params()
            gp = dataclasses.replace(gp, gps_latency_s=0.0 if sp.is_ideal else float(sp.gps.latency_s))
        return gp

    def autopilot_gains(self):

        return _to_dataclass(AutopilotGains, self.spec.autopilot)

    def onboard_config(self):

        m, s, o = self.spec.mission, self.spec.start, self.spec.origin
        loiter_r_m = m.loiter_radius_m
        if self.spec.planner.wind_aware != "none":
            # the goal loiter is part of the flight the wind-aware plan must fly within the bank
            # budget: its ground radius grows to (Va + W)^2 / (g tan phi), direction kept

            need = ground_turn_radius_m(s.airspeed_mps, math.hypot(*self.mean_wind_ned_mps()[:2]),
                                        self.spec.planner.wind_bank_deg * DEG)
            loiter_r_m = math.copysign(max(abs(loiter_r_m), need), loiter_r_m)
        return OnboardConfig(
            mission=m.number, guidance_l_m=m.guidance_l_m, rudder_trim_rad=m.rudder_trim_deg * DEG,
            target_height_m=m.target_height_m if m.target_height_m is not None else s.alt_m,
            target_phi_rad=m.target_phi_deg * DEG, loiter_r_m=loiter_r_m,
            zero_lat_deg=o.lat_deg, zero_lon_deg=o.lon_deg, zero_alt_m=o.alt_m, beta_gain=m.beta_gain,
            cruise_vel_mps=m.cruise_airspeed_mps if m.cruise_airspeed_mps is not None else s.airspeed_mps,
            vel_kp=m.vel_kp, vel_ki=m.vel_ki)

    def uplink_packets(self) -> list[tuple[float, bytes]]:
        """Timed packets, encoded as the ground station would send them (fields on top of the
        configuration in force at take-off)."""

        base = uplink.to_json(self.onboard_config())
        out = []
        for u in self.spec.uplink:
            out.append((u.t_s, uplink.encode(uplink.from_json({**base, **u.fields}))))
        return out

    def expectations(self) -> dict:

        return {k: (Band(v.min, v.max, v.after_s, v.until_s) if isinstance(v, BandSpec) else v)
                for k, v in self.spec.expect.items()}

    def problem(self, loc: tuple, reason: str, value: Any = None, has_value: bool = False) -> Problem:
        if self._doc is not None:
            return self._doc.problem(loc, reason, value, has_value)
        return Problem(self.source, None, path_str(loc), reason, value, has_value)


def deep_merge(base: Any, over: Any) -> Any:
    """over's keys replace base's, recursively into mappings (lists are replaced whole)."""
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for k, v in over.items():
            out[k] = deep_merge(base[k], v) if k in base else v
        return out
    return over


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _semantic_problems(sc: Scenario) -> list[Problem]:
    """Checks across keys that a schema cannot express."""
    spec = sc.spec
    out: list[Problem] = []
    p = spec.planner
    if p.grid_m >= p.search_radius_m:
        out.append(sc.problem(("planner", "grid_m"),
                              f"must be smaller than planner.search_radius_m ({p.search_radius_m:g})", p.grid_m, True))
    cells = _lattice_cells(spec)
    if cells > MAX_LATTICE_CELLS:
        return [sc.problem(("map", "extent_ne_m"), f"the planner's lattice would have {cells:.3g} cells (extent "
                           f"area / planner.grid_m^2 x planner.heading_bins), more than {MAX_LATTICE_CELLS:,}: use a "
                           "larger planner.grid_m or a smaller extent", spec.map.extent_ne_m, True)]
    out.extend(_height_problems(sc))
    out.extend(_expect_problems(sc))
    world = sc.world()
    digest = tables.map_digest(world)  # a campaign's runs share one map: its checks are made once
    for key, reason in tables.map_problems(world, digest):
        out.append(sc.problem(_loc_from_path("map." + key), reason))
    if any(pr.path.startswith("map.no_fly") for pr in out):
        return out  # geometry queries on a broken polygon would only add noise

    def check_point(loc: tuple, pos: list[float]) -> None:
        pt = np.asarray([pos], dtype=float)
        if not world.inside_extent(pt)[0]:
            out.append(sc.problem(loc, "outside map.extent_ne_m", pos, True))
            return
        c = min_clearance_m(world, pt)  # the zone checks' law: a start accepted here is not inside at row 0
        if c < 0.0:
            out.append(sc.problem(loc, "inside a no-fly zone", pos, True))
        elif c < p.margin_m:
            out.append(sc.problem(loc, f"within planner.margin_m ({p.margin_m:g} m) of a no-fly zone "
                                       f"(clearance {c:.1f} m)", pos, True))

    try:
        spec.wind.params()
    except ValueError as exc:
        out.append(sc.problem(("wind",), str(exc)))
    try:
        spec.sensors.params()
    except ValueError as exc:
        out.append(_located(sc, "sensors", str(exc)))
    if spec.uplink:

        base = uplink.to_json(sc.onboard_config())
        for i, u in enumerate(spec.uplink):
            try:
                uplink.from_json({**base, **u.fields})
            except uplink.UplinkError as exc:
                for line in exc.problems:
                    out.append(sc.problem(("uplink", i, "fields"), line))

    if not any(pr.path.startswith("wind") for pr in out):
        try:
            sc.initial_condition()
        except InputError as exc:
            out.extend(exc.problems)
    if spec.mission.number == 4 and spec.goal is None:
        out.append(sc.problem(("mission", "number"), "mission 4 flies a plan and needs a goal section", 4, True))
    if spec.threats is not None:

        fixed = [(i, z) for i, z in enumerate(spec.threats.zones) if z.on_path is None]
        shapes = [ZoneSpec(polygon_ne_m=z.polygon_ne_m, circle=z.circle) for _, z in fixed]
        probe = Scenario(spec.model_copy(update={"map": spec.map.model_copy(update={"no_fly": shapes})}), sc.source)
        for key, reason in probe.world().problems():
            k = int(key.split("[")[1].split("]")[0])
            rest = key.split("]", 1)[1].lstrip(".")
            out.append(sc.problem(("threats", "zones", fixed[k][0]) + _loc_from_path(rest), reason))
        if not any(pr.path.startswith("threats") for pr in out):
            out.extend(_threat_over_start(sc))
    check_point(("start", "pos_ne_m"), spec.start.pos_ne_m)
    if spec.goal is not None:
        check_point(("goal", "pos_ne_m"), spec.goal.pos_ne_m)
    return out


def _lattice_cells(spec: ScenarioSpec) -> float:
    """Lattice points over the extent (planner.astar.start_lattice) times the heading bins, as a
    float (an extent of 1e300 m must not overflow an int)."""
    (n0, e0), (n1, e1) = spec.map.extent_ne_m
    g = spec.planner.grid_m
    return (math.floor((n1 - n0) / g) + 1.0) * (math.floor((e1 - e0) / g) + 1.0) * spec.planner.heading_bins \
        if math.isfinite((n1 - n0) * (e1 - e0)) else math.inf


def _height_problems(sc: Scenario) -> list[Problem]:
    """Heights above the origin that are at or below the flat ground: they cannot be flown."""
    spec, out = sc.spec, []
    ground = spec.map.terrain_alt_m
    if spec.start.alt_m <= ground:
        out.append(sc.problem(("start", "alt_m"), f"is at or below the ground (map.terrain_alt_m {ground:g} m): "
                              "heights are above the origin", spec.start.alt_m, True))
    target = spec.mission.target_height_m
    if target is not None and target <= ground:
        out.append(sc.problem(("mission", "target_height_m"), f"is at or below the ground (map.terrain_alt_m "
                              f"{ground:g} m): heights are above the origin", target, True))
    return out


def flight_statuses() -> tuple[str, ...]:
    """Every status a flight can end with (sim.core.plant STATUS_*), as expect.status may name."""
    return tuple(v for k, v in vars(plant_statuses).items() if k.startswith("STATUS_") and isinstance(v, str))


def _expect_problems(sc: Scenario) -> list[Problem]:
    """expect: entries that name no metric, or can never hold."""
    out = []
    known = (set(METRIC_KEYS) | set(SERIES_NAMES) | set(COLUMNS)
             | {c[:-4] + "_deg" for c in COLUMNS if c.endswith("_rad")})
    statuses = flight_statuses()
    for key, want in sc.spec.expect.items():
        loc = ("expect", key)
        if key not in known:
            out.append(sc.problem(loc, "unknown metric or channel"))
        elif key == "status":
            if not (isinstance(want, str) and want in statuses):
                out.append(sc.problem(loc, f"must be one of {', '.join(statuses)}", _plain(want), True))
        elif key == "reached_goal":
            if not isinstance(want, bool):
                out.append(sc.problem(loc, "must be true or false (unquoted)", _plain(want), True))
        elif not isinstance(want, BandSpec):
            out.append(sc.problem(loc, "only reached_goal and status take a plain value", want, True))
        elif want.min is None and want.max is None:
            out.append(sc.problem(loc, "a band needs min or max"))
        elif want.min is not None and want.max is not None and want.min > want.max:
            out.append(sc.problem(loc + ("min",), f"is above max ({want.max:g}): the band can never hold",
                                  want.min, True))
        elif want.until_s is not None and want.until_s < want.after_s:
            out.append(sc.problem(loc + ("until_s",), f"is before after_s ({want.after_s:g} s): the window is empty",
                                  want.until_s, True))
    return out


def _plain(value: Any) -> Any:
    return value.model_dump(exclude_unset=True) if isinstance(value, BaseModel) else value


def _threat_over_start(sc: Scenario) -> list[Problem]:
    """Threat zones that exist at t = 0 s and cover the start: the flight would begin inside one."""
    spec, out = sc.spec, []
    start = np.asarray([spec.start.pos_ne_m], dtype=float)
    extent = np.asarray(spec.map.extent_ne_m, dtype=float)
    for i, z in enumerate(spec.threats.zones if spec.threats is not None else ()):
        if z.appear_s > 0.0:
            continue
        if z.on_path is not None:
            # its centre lies within ahead_m + |lateral_m| of the start, however the plan turns
            o = z.on_path
            inside = o.radius_m > o.ahead_m + abs(o.lateral_m)
        else:
            zone = (PolygonZone(np.asarray(z.polygon_ne_m, dtype=float)) if z.polygon_ne_m is not None else
                    CircleZone(np.asarray(z.circle.center_ne_m, dtype=float), float(z.circle.radius_m)))
            inside = min_clearance_m(NoFlyMap(extent, (zone,)), start) < 0.0  # the zone checks' law
        if inside:
            out.append(sc.problem(("threats", "zones", i, "appear_s"), "the zone covers start.pos_ne_m from t = 0 s: "
                                  "the flight would begin inside it (appear later, or move it)", z.appear_s, True))
    return out


def _located(sc: Scenario, section: str, message: str) -> Problem:
    """A ValueError text `sensors.gps.latency_s must be ...` as a problem located at that key."""
    head, _, rest = message.partition(" ")
    if head.rstrip(":").startswith(section + ".") and rest:
        return sc.problem(_loc_from_path(head.rstrip(":")), rest)
    return sc.problem((section,), message)


def _loc_from_path(path: str) -> tuple:
    loc: list = []
    for part in path.replace("]", "").split("."):
        name, *idx = part.split("[")
        if name:
            loc.append(name)
        loc.extend(int(i) for i in idx)
    return tuple(loc)


def scenario_from_dict(data: Any, source: str = "<scenario>", doc: LinedDoc | None = None) -> Scenario:
    """Validate already-parsed data (e.g. a campaign's base scenario with overrides)."""
    if doc is None:
        doc = LinedDoc(data, {}, source)
    if not isinstance(data, dict):
        raise InputError([Problem(source, 1, "", "a scenario file is a mapping of sections",
                                  type(data).__name__, True)])
    try:
        spec = ScenarioSpec.model_validate(data)
    except ValidationError as exc:
        raise InputError(problems_from_validation(doc, exc)) from None
    sc = Scenario(spec, source, doc)
    problems = _semantic_problems(sc)
    if problems:
        raise InputError(problems)
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file. Raises sim.config.yamlio.InputError listing every problem."""
    doc = load_yaml(path)
    return scenario_from_dict(doc.data, str(path), doc)
