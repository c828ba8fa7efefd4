"""Performance of the JSBSim Skyscout, measured in JSBSim, each figure beside its physical band.

Stall, trim authority, lift/drag, cruise power, climb and propeller thrust, all from the JSBSim
model itself (the project's trim, sim.plants.jsbsim.trim, at 100 m over the test site): what a
flight-dynamics engineer checks before trusting an airframe (issue 14). The bands and their
sources are in BANDS; sim.model_id.fidelity puts these rows in its report and `skyscout fidelity
--strict` fails on any row outside its band.
"""

from __future__ import annotations

import math

import numpy as np

from skyscout.sim.core.plant import InitialCondition
from skyscout.sim.model_id import fit
from skyscout.sim.plants.jsbsim.plant import JsbsimPlant
from skyscout.sim.plants.jsbsim.properties import FT_M, HP_W, LBF_N, PROPS
from skyscout.sim.plants.jsbsim.trim import BodyState, Controls, TrimError, TrimTarget, set_ic, stall_speed_1g, trim_fdm

# Speeds of the L/D rows [m/s], of the best-L/D search, and of the thrust rows
LD_SPEEDS_MPS = (10.0, 13.0, 16.0)
BEST_LD_GRID_MPS = tuple(float(v) for v in np.arange(8.0, 20.01, 0.5))
THRUST_SPEEDS_MPS = (0.0, 5.0, 9.0, 13.0, 16.0, 20.0)
CRUISE_MPS = 13.0
ELEVATOR_SPARE_RAD = fit.ELEVATOR_SPARE_RAD

# Polar bounds of issue 14 (sim/model_id/fit.py BOUNDS has their sources): CD0 and K = 1/(pi e AR)
CD0_RANGE = (fit.BOUNDS["CD0"][0], fit.BOUNDS["CD0"][1])
K_RANGE = (fit.BOUNDS["K"][0], fit.BOUNDS["K"][1])
PROP_EFFICIENCY_RANGE = (0.5, 0.8)  # small fixed-pitch propellers near their cruise J (UIUC vol. 1 eta(J))
CLMAX_TRIM_RANGE = (0.9, 1.35)  # trimmed CLmax of a low-Re trainer wing (Selig et al., Summary of Low-Speed
#                                  Airfoil Data vols 1-3: section Clmax 1.2-1.5 at Re 1.5e5, less the trim load)
SOURCES = {
    "stall": "trimmed CLmax 0.9-1.35 of a low-Re trainer wing (Selig et al., Summary of Low-Speed Airfoil Data) "
             "at the Skyscout's wing loading",
    "lowest": "issue 14: trimmable down to 1.15 x the 1 g stall with >= 3 deg of elevator to spare",
    "ld": "parabolic polar at this speed's CL with CD0 0.03-0.05, Oswald e 0.7-0.9 (Raymer 12.5, Hoerner), "
          "+/-10 % for the trim (tail load, thrust line)",
    "best_ld": "issue 14: best L/D of a 1.7 m foam trainer 7-12",
    "power": "drag x V / propeller efficiency 0.5-0.8, drag from the polar bounds at 13 m/s",
    "climb": "climb margin >= 2 m/s for a moderate-turbulence downdraft; <= 6 m/s (thrust/weight 0.65)",
    "thrust": "UIUC APC 10x7E C_T(J), C_P(J) at the motor's shaft power (aircraft/skyscout/Engines), +/-3 %",
    "static": "identified.yaml throttle_gf_per_norm: the surrogate's full-throttle thrust, +/-2 %",
    "lag": "a brushless motor and ESC respond in ~0.05-0.1 s",
}
# Rows shown but exempt from --strict, and why (documented as unmatchable in JSBSim's models)
EXEMPT = {
    "thrust lag at cruise": "FGTrim's 0.5 s engine steady-state step needs propeller ixx 4e-4 kg m^2, ~6 x physical "
                            "(aircraft/skyscout/Engines/apc_10x7e.xml): the rpm lag is that much slower",
}


def row_names() -> tuple[str, ...]:
    """The names of measure()'s rows, in order (what `skyscout fidelity --band NAME=LO:HI` accepts)."""
    return ("1 g stall speed", "lowest trimmable speed", *(f"L/D at {v:.0f} m/s" for v in LD_SPEEDS_MPS), "best L/D",
            "cruise electric power (shaft) at 13 m/s", "full-throttle climb rate at 13 m/s",
            *(n for v in THRUST_SPEEDS_MPS for n in ((f"full-throttle thrust at {v:.0f} m/s",)
                                                      + (("static thrust (full throttle)",) if v == 0.0 else ()))),
            "thrust lag at cruise")


def _ic(v_mps: float) -> InitialCondition:
    return InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=v_mps)


def _row(name: str, value: float, lo: float, hi: float, unit: str, source: str, **extra) -> dict:
    ok = bool(lo <= value <= hi) if math.isfinite(value) else False
    row = {"name": name, "value": float(value), "lower": float(lo), "upper": float(hi), "unit": unit,
           "source": source, "ok": ok, "exempt": name in EXEMPT, "why": EXEMPT.get(name, "")}
    row.update(extra)
    return row


class _Jsb:
    """One JSBSim Skyscout, trimmed at 13 m/s, whose FDM the measurements re-trim."""

    def __init__(self):
        self.plant = JsbsimPlant()
        self.plant.reset(_ic(CRUISE_MPS))
        self.fdm = self.plant.fdm
        self.k = self.fdm[PROPS["max_deflection_rad"]]
        self.alpha_stall_rad = self.fdm[PROPS["aero_coeff_prefix"] + "alpha_stall_rad"]

    def trim(self, v_mps: float):
        """Level trim at v (or None when there is none inside the control limits and below the stall)."""
        try:
            tp = trim_fdm(self.fdm, TrimTarget(airspeed_mps=v_mps))
        except TrimError:
            return None
        if tp.state.alpha_rad > self.alpha_stall_rad:
            return None
        return tp

    def lift_drag_n(self) -> tuple[float, float]:
        f = self.fdm
        return f["forces/fwz-aero-lbs"] * LBF_N, f["forces/fwx-aero-lbs"] * LBF_N

    def lod(self, v_mps: float) -> float:
        tp = self.trim(v_mps)
        if tp is None:
            return float("nan")
        lift, drag = self.lift_drag_n()
        return lift / drag

    def weight_n(self) -> float:
        return self.fdm[PROPS["mass_slug"]] * 14.593902937 * self.plant.fdm["accelerations/gravity-ft_sec2"] * FT_M

    def qbar_s(self, v_mps: float) -> float:
        rho = self.fdm["atmosphere/rho-slugs_ft3"] * 14.593902937 / FT_M**3
        return 0.5 * rho * v_mps**2 * self.fdm["metrics/Sw-sqft"] * FT_M**2


def stall_speed_mps(j: _Jsb) -> tuple[float, float]:
    """1 g stall speed [m/s] and the trimmed CLmax, from JSBSim (sim.plants.jsbsim.trim.stall_speed_1g)."""
    return stall_speed_1g(j.fdm)


def lowest_trimmable_mps(j: _Jsb, v_hi: float = CRUISE_MPS) -> tuple[float, float]:
    """Lowest level-trim speed [m/s] (to 0.05 m/s) with >= 3 deg of elevator to spare, and that
    trim's elevator [rad]."""
    lim = j.k - ELEVATOR_SPARE_RAD

    def ok(v):
        tp = j.trim(v)
        return tp is not None and abs(tp.cmd.elevator_rad) <= lim

    lo, hi = 4.0, v_hi
    while hi - lo > 0.05:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    tp = j.trim(hi)
    return hi, tp.cmd.elevator_rad


def _propeller_reference_n(v_mps: float) -> float:
    af = fit.Airframe()
    return fit.propeller_thrust(af.prop, af.rho_kgpm3, v_mps, 1.0)[0]


def full_throttle_thrust_n(j: _Jsb, v_mps: float, alpha_rad: float = 0.0) -> float:
    """JSBSim's steady thrust [N] at full throttle at airspeed v along the thrust axis (rpm settled)."""
    set_ic(j.fdm, BodyState(max(v_mps, 1e-3), alpha_rad, 0.0, 0.0, alpha_rad, 0.0), Controls(1.0, 0.0))
    return j.fdm[PROPS["thrust_lbf"]] * LBF_N


def thrust_lag_s(j: _Jsb) -> float:
    """The propeller rpm (thrust) time constant [s] at the cruise trim, from the propeller's own
    tables and ixx (sim.model_id.fit.rpm_time_constant_s: what JSBSim's FGPropeller integrates)."""
    tp = j.trim(CRUISE_MPS)
    af = fit.Airframe()
    u = tp.state.airspeed_mps * math.cos(tp.state.alpha_rad)
    return fit.rpm_time_constant_s(af.prop, af.rho_kgpm3, u, tp.controls.throttle_norm)


def measure() -> list[dict]:
    """Every performance row: value, band, unit, source, ok, exempt."""
    j = _Jsb()
    rows = []
    vs, clmax = stall_speed_mps(j)
    w = j.weight_n()
    cl_lo, cl_hi = CLMAX_TRIM_RANGE
    qs_per_v2 = j.qbar_s(1.0)
    rows.append(_row("1 g stall speed", vs, math.sqrt(w / (qs_per_v2 * cl_hi)), math.sqrt(w / (qs_per_v2 * cl_lo)),
                     "m/s", SOURCES["stall"], clmax_trim=clmax))
    v_low, de_low = lowest_trimmable_mps(j)
    rows.append(_row("lowest trimmable speed", v_low, 0.0, fit.AUTHORITY_STALL_FACTOR * vs, "m/s", SOURCES["lowest"],
                     elevator_deg=math.degrees(de_low), ratio_to_stall=v_low / vs))
    for v in LD_SPEEDS_MPS:
        cl = w / (qs_per_v2 * v * v)
        lo = 0.9 * cl / (CD0_RANGE[1] + K_RANGE[1] * cl * cl)
        hi = 1.1 * cl / (CD0_RANGE[0] + K_RANGE[0] * cl * cl)
        rows.append(_row(f"L/D at {v:.0f} m/s", j.lod(v), lo, hi, "-", SOURCES["ld"], cl=cl))
    grid = [(j.lod(v), v) for v in BEST_LD_GRID_MPS]
    best, v_best = max((g for g in grid if math.isfinite(g[0])), default=(float("nan"), float("nan")))
    rows.append(_row("best L/D", best, *fit.BEST_LD_RANGE, "-", SOURCES["best_ld"], at_mps=v_best))
    tp = j.trim(CRUISE_MPS)
    power_w = j.fdm[PROPS["engine_power_hp"]] * HP_W
    lift, drag = j.lift_drag_n()
    cl = w / (qs_per_v2 * CRUISE_MPS**2)
    d_lo = qs_per_v2 * CRUISE_MPS**2 * (CD0_RANGE[0] + K_RANGE[0] * cl * cl)
    d_hi = qs_per_v2 * CRUISE_MPS**2 * (CD0_RANGE[1] + K_RANGE[1] * cl * cl)
    rows.append(_row("cruise electric power (shaft) at 13 m/s", power_w, d_lo * CRUISE_MPS / PROP_EFFICIENCY_RANGE[1],
                     d_hi * CRUISE_MPS / PROP_EFFICIENCY_RANGE[0], "W", SOURCES["power"],
                     throttle=tp.controls.throttle_norm, propulsive_efficiency=drag * CRUISE_MPS / power_w))
    t_full = full_throttle_thrust_n(j, CRUISE_MPS, tp.state.alpha_rad)
    climb = (t_full - drag) * CRUISE_MPS / w
    rows.append(_row("full-throttle climb rate at 13 m/s", climb, 2.0, 6.0, "m/s", SOURCES["climb"],
                     note="(T_full - D) V / W at the level trim's drag"))
    gf = fit.load_identified().throttle_gf_per_norm * 9.80665e-3
    for v in THRUST_SPEEDS_MPS:
        t = full_throttle_thrust_n(j, v)
        ref = _propeller_reference_n(v)
        rows.append(_row(f"full-throttle thrust at {v:.0f} m/s", t, 0.97 * ref, 1.03 * ref, "N", SOURCES["thrust"],
                         reference=ref))
        if v == 0.0:
            rows.append(_row("static thrust (full throttle)", t / 9.80665e-3, 0.98 * gf / 9.80665e-3,
                             1.02 * gf / 9.80665e-3, "gf", SOURCES["static"]))
    rows.append(_row("thrust lag at cruise", thrust_lag_s(j), 0.05, 0.1, "s", SOURCES["lag"]))
    assert tuple(r["name"] for r in rows) == row_names()
    return rows
