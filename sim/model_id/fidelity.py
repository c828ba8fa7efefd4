"""Fidelity of the JSBSim Skyscout against the identified linear model (thesis eqs 4.5-4.8).

Trims JSBSim at the identified trim point (13 m/s, 100 m), linearises it (SI, identified state
order, thesis input units and signs), and compares modes (the short period and phugoid with the
propeller's rpm as a state, sim/model_id/fit.py longitudinal_model_with_rpm, as JSBSim flies
them; the quasi-steady ones shown beside), moment-row derivatives and every matrix entry;
flies the thesis Table 4.1 identification inputs through the nonlinear JSBSim plant and compares
p, q, r, phi, theta with the identified model's response (NRMSE); checks
every fitted coefficient against its physical bound (sim/model_id/fit.py BOUNDS); draws Bode plots
(each magnitude in its own unit) and the doublet time histories it scores; says
which sideslip (beta_dot) row the linear surrogate flies and whether its stored copy is current.
"""

from __future__ import annotations

import inspect
import json
import math
from pathlib import Path

import numpy as np
import yaml

from skyscout.gnc.state import SurfaceCmd
from skyscout.sim.core import resources
from skyscout.sim.core.files import save_figure_atomic, write_text_atomic
from skyscout.sim.core.plant import CALM, InitialCondition
from skyscout.sim.model_id import fit, performance
from skyscout.sim.plants.jsbsim.linearize import LAT_STATES, LONG_STATES, linearize, to_thesis_inputs
from skyscout.sim.plants.jsbsim.plant import JsbsimPlant
from skyscout.sim.plants.jsbsim.trim import TrimTarget, trim_fdm
from skyscout.sim.plants.linear.plant import (
    PHYSICAL_SIDESLIP_KEY,
    REGENERATE_CMD,
    SIDESLIP_ROWS,
    LinearPlant,
    sideslip_equation,
)

# Target tolerances (issue 3): frequency / inverse time constant 10 %, damping 0.05,
# derivatives 10 %, doublet NRMSE 15 %.
FREQ_TOL_REL = 0.10
ZETA_TOL_ABS = 0.05
DERIV_TOL_REL = 0.10
NRMSE_TOL = 0.15

# Entries of the identified matrices that no rigid body with physical coefficients reproduces
# (notes/thesis-reading.md), and the moment-row derivatives the fit cannot match because of them.
UNMATCHABLE = {
    ("long", "A", 0, 0): "X_V = 0: drag alone gives X_V = -2 D/(m V) ~ -0.3 1/s at constant thrust",
    ("long", "A", 0, 1): "X_alpha = +25: physical (L - dD/dalpha) qS/m ~ +5; 25 needs five times the lift",
    ("long", "A", 1, 2): "alpha-dot/theta = 0.94: in level flight d(alpha-dot)/d(theta) = -(g/V) sin(gamma0) = 0",
    ("long", "A", 1, 3): "alpha-dot/q = 2.22: a rigid body gives 1 - qS c CLq/(2 m V^2) ~ 0.9-1.0",
    ("long", "A", 3, 0): "M_V = -0.12: with speed-independent coefficients and constant thrust M_V comes only "
                         "from the aero moment (~V^2) that balances the thrust moment: +2 zT T/(V Iyy) > 0 "
                         "for a thrust line zT above the CG",
    ("long", "A", 3, 3): "M_q = -0.66: with alpha-dot/q ~ 1 the short period wn^2 ~ (Z_a/V) M_q - M_a; "
                         "wn 8.1 at zeta 0.76 with M_a -23.5 needs M_q ~ -3 to -5 (the identified model "
                         "gets it from alpha-dot/q = 2.22)",
    ("long", "B", 0, 1): "X_de = +10 m/s^2/rad: an elevator makes drag, not thrust (physical ~ 0)",
    ("long", "B", 1, 1): "alpha-dot/de = +3.2: a trailing-edge-down elevator adds lift, so alpha-dot/de < 0",
    ("lat", "A", 0, 0): "Y_beta = 0: fuselage and fin side force always give Y_beta < 0",
    ("lat", "A", 0, 2): "beta-dot/p = -0.17: a rigid body gives +sin(alpha0) + Y_p/(mV) ~ 0",
    ("lat", "A", 0, 3): "beta-dot/r = -1.63: a rigid body gives -cos(alpha0) + Y_r/(mV) ~ -1",
    ("lat", "A", 1, 3): "phi-dot/r = -0.094: tan(theta0) > 0 in level cruise (theta0 = alpha0 > 0)",
    ("lat", "A", 2, 3): "L_r = 10.4 needs Cl_r ~ 0.33, three times the wing's ~CL/4 = 0.1 plus fin; with "
                        "L_r weighted fully the fit reached L_r -17 % only by pushing L_beta -14 % and "
                        "N_r +15 % (spiral ~ L_b N_r - L_r N_b), so it keeps Cl_r = 0.18",
    ("lat", "B", 0, 0): "Y_da = -1.4: ailerons make almost no side force",
    ("lat", "B", 0, 1): "Y_dr = -1.7: a trailing-edge-left rudder pushes the tail right, so Y_dr > 0",
}


# Doublet channels that miss the target, and why.
DOUBLET_NOTES = {
    "throttle": "the identified pitch response to thrust comes from M_dt = -0.0039 with M_V = -0.12 and "
                "the unphysical alpha-dot/theta; the JSBSim thrust line sits ~7 cm above the CG (M_dt -0.007), "
                "which gives the phugoid its frequency (M_V > 0); fitting M_dt instead cost the short period and "
                "M_alpha (sim/model_id/fit.py EXTRA_DERIVS). The propeller does not let it pass: its thrust lags "
                "the throttle by ~0.8 s (ixx for FGTrim, performance table) and falls with airspeed, and a "
                "300 gf doublet is ~70 % of the cruise thrust: far from linear",
}


def identified_ic(idm: fit.Identified) -> InitialCondition:
    return InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=idm.alt_m, heading_rad=0.0, airspeed_mps=idm.airspeed_mps)


# Modes of the JSBSim model that miss their target for a documented physical reason (shown,
# exempt from --strict). Empty: a mode that misses its band fails --strict.
MODE_NOTES: dict[tuple[str, str], str] = {}

# Modes that miss their target, judged (--strict fails on them), with why (shown on the row).
# Measured with sim/model_id/fit.py (issue 14): minimising the short-period damping alone with
# walls on every other band (sp wn, phugoid, M_alpha within their 10 % / 0.05) reached 0.827.
MODE_SHORT: dict[tuple[str, str], str] = {
    ("short_period", "zeta"): "cannot be met inside the physical bounds: with alpha-dot/q ~ 0.97 (a rigid "
                              "body) wn^2 ~ (Z_a/V) M_q - M_a and 2 zeta wn ~ -(Z_a/V + M_q); CL_alpha >= 4.61/rad "
                              "(lifting line -10 %) gives Z_a/V <= -8.9 1/s, and with |M_alpha| <= 1.1 x 23.5 and "
                              "wn >= 0.9 x 8.1 the least damping is ~0.82-0.83 (the fit minimising it alone reached "
                              "0.827). Damping inside 0.05 needs M_alpha ~ -29 (-24 %): the identified 0.76 rests on "
                              "alpha-dot/q = 2.22 (UNMATCHABLE)",
}


def _mode_rows(m: fit.Modes, mi: fit.Modes, exempt_documented: bool = True) -> list[dict]:
    rows = []
    for (mode, q), v, vi in (
        (("short_period", "wn_radps"), m.sp_wn, mi.sp_wn), (("short_period", "zeta"), m.sp_zeta, mi.sp_zeta),
        (("phugoid", "wn_radps"), m.ph_wn, mi.ph_wn), (("phugoid", "zeta"), m.ph_zeta, mi.ph_zeta),
        (("roll_subsidence", "inv_tau_1ps"), m.roll_inv_tau, mi.roll_inv_tau),
        (("dutch_roll", "wn_radps"), m.dr_wn, mi.dr_wn), (("dutch_roll", "zeta"), m.dr_zeta, mi.dr_zeta),
        (("spiral", "inv_tau_1ps"), m.spiral_inv_tau, mi.spiral_inv_tau),
    ):
        if q == "zeta":
            err, ok = v - vi, abs(v - vi) <= ZETA_TOL_ABS
            tol = f"+/-{ZETA_TOL_ABS}"
        else:
            err, ok = (v - vi) / abs(vi), abs(v - vi) <= FREQ_TOL_REL * abs(vi)
            tol = f"+/-{100 * FREQ_TOL_REL:.0f}%"
        why = MODE_NOTES.get((mode, q), "") if exempt_documented else ""
        short = MODE_SHORT.get((mode, q), "") if exempt_documented else ""
        row = {"mode": mode, "quantity": q, "jsbsim": v, "identified": vi, "error": err,
               "tolerance": tol, "ok": bool(ok), "exempt": bool(why) and not ok,
               "why": (why or short) if not ok else ""}
        if q == "inv_tau_1ps":
            row.update(tau_s_jsbsim=1.0 / v, tau_s_identified=1.0 / vi)
        rows.append(row)
    return rows


def _entries(lm, idm) -> list[dict]:
    out = []
    for blk, names, mats in (("long", LONG_STATES, (("A", lm.A_long, idm.A_long), ("B", lm.B_long, idm.B_long))),
                             ("lat", LAT_STATES, (("A", lm.A_lat, idm.A_lat), ("B", lm.B_lat, idm.B_lat)))):
        inputs = ("throttle_gf", "elevator") if blk == "long" else ("aileron", "rudder")
        for mat, M, Mi in mats:
            for i in range(M.shape[0]):
                for j in range(M.shape[1]):
                    col = names[j] if mat == "A" else inputs[j]
                    key = (blk, mat, i, j)
                    out.append({"block": blk, "matrix": mat, "row": f"d{names[i]}/dt", "col": col,
                                "jsbsim": float(M[i, j]), "identified": float(Mi[i, j]),
                                "unmatchable": key in UNMATCHABLE, "why": UNMATCHABLE.get(key, "")})
    return out


def _fly_doublet(d: fit.Doublet, idm: fit.Identified) -> dict[str, np.ndarray]:
    """Nonlinear JSBSim response (deviation from trim) to one Table 4.1 input, at 50 Hz."""
    plant = JsbsimPlant()
    s0 = plant.reset(identified_ic(idm))
    c0 = plant.trim_cmd()
    t = np.arange(0.0, fit.DOUBLET_T_S + 1e-9, fit.DOUBLET_DT_S)
    u = fit.doublet_input(d, t)
    sign = idm.sign
    rec = {k: [] for k in ("p", "q", "r", "phi", "theta", "V", "alpha", "beta")}

    def log(s):
        rec["p"].append(s.omega_frd_radps[0] - s0.omega_frd_radps[0])
        rec["q"].append(s.omega_frd_radps[1] - s0.omega_frd_radps[1])
        rec["r"].append(s.omega_frd_radps[2] - s0.omega_frd_radps[2])
        rec["phi"].append(s.roll_rad - s0.roll_rad)
        rec["theta"].append(s.pitch_rad - s0.pitch_rad)
        rec["V"].append(s.airspeed_mps - s0.airspeed_mps)
        rec["alpha"].append(s.alpha_rad - s0.alpha_rad)
        rec["beta"].append(s.beta_rad - s0.beta_rad)

    log(s0)
    for k in range(len(t) - 1):
        v = u[k]
        cmd = SurfaceCmd(
            aileron_rad=c0.aileron_rad + (v / sign["aileron"] if d.name == "aileron" else 0.0),
            elevator_rad=c0.elevator_rad + (v / sign["elevator"] if d.name == "elevator" else 0.0),
            rudder_rad=c0.rudder_rad + (v / sign["rudder"] if d.name == "rudder" else 0.0),
            throttle_norm=c0.throttle_norm + (v / idm.throttle_gf_per_norm / sign["throttle"]
                                              if d.name == "throttle" else 0.0),
        )
        log(plant.step(cmd, CALM, fit.DOUBLET_DT_S))
    return {k: np.array(v) for k, v in rec.items()}


def _bounds_rows() -> list[dict]:
    p = fit.read_xml_params()
    rows = []
    for n, (lo, hi, why) in fit.BOUNDS.items():
        v = p[n]
        span = hi - lo
        tol = 1e-5 * span  # the XML holds 6-8 significant digits
        rows.append({"name": n, "value": v, "lower": lo, "upper": hi, "inside": bool(lo - tol <= v <= hi + tol),
                     "on_bound": bool(min(v - lo, hi - v) < 1e-3 * span), "source": why})
    return rows


BODE_CHANNELS = (("long", 1, "q", "q / elevator"), ("long", 1, "theta", "theta / elevator"),
                 ("lat", 0, "p", "p / aileron"), ("lat", 0, "phi", "phi / aileron"),
                 ("lat", 1, "r", "r / rudder"), ("lat", 0, "r", "r / aileron"))


def model_units(path: Path | None = None) -> dict:
    """The identified model's units as identified.yaml defines them: {"long" | "lat": {"states":
    {name: unit}, "inputs": [(name, unit), ...]}} (throttle in gf, surfaces in rad, thesis signs)."""
    doc = yaml.safe_load(Path(path or resources.identified_model_path()).read_text())
    out = {}
    for blk, key in (("long", "longitudinal"), ("lat", "lateral")):
        d = doc[key]
        out[blk] = {"states": dict(zip(d["state_names"], d["state_units"])),
                    "inputs": list(zip(d["input_names"], d["input_units"]))}
    return out


def _ratio_unit(num: str, den: str) -> str:
    """"(rad/s)/rad", "rad/rad", "(m/s)/gf": a transfer function's unit."""
    num, den = (f"({u})" if "/" in u else u for u in (num, den))
    return f"{num}/{den}"


def _input_words(name: str) -> str:
    return "aileron (thesis sign: + rolls left)" if name == "aileron" else name


def doublets_png_path(png: Path) -> Path:
    """Where the doublet time histories go: beside the Bode plot, same stem + '-doublets.png'."""
    png = Path(png)
    return png.with_name(png.stem + "-doublets.png")


def _bode_figure(plt, lm, idm, units: dict):
    """Bode magnitude and phase of BODE_CHANNELS, identified against JSBSim; each magnitude in dB
    of its own unit (output unit per input unit, identified.yaml's)."""
    w = np.logspace(-1, 2, 300)
    fig, axes = plt.subplots(2, len(BODE_CHANNELS), figsize=(4 * len(BODE_CHANNELS), 6.5), sharex=True)
    for c, (blk, j, out, title) in enumerate(BODE_CHANNELS):
        k = fit._OUT_INDEX[blk][out]
        in_name, in_unit = units[blk]["inputs"][j]
        unit = _ratio_unit(units[blk]["states"][out], in_unit)
        for (A, B), lab, sty in ((((idm.A_long, idm.B_long) if blk == "long" else (idm.A_lat, idm.B_lat)),
                                  "identified", "k-"),
                                 (((lm.A_long, lm.B_long) if blk == "long" else (lm.A_lat, lm.B_lat)),
                                  "JSBSim", "r--")):
            g = fit._freq_resp(A, B, j, k, w)
            axes[0, c].semilogx(w, 20 * np.log10(np.abs(g)), sty, label=lab)
            axes[1, c].semilogx(w, np.degrees(np.unwrap(np.angle(g))), sty, label=lab)
        axes[0, c].set_title(f"{out} / {_input_words(in_name)}", fontsize=10)
        axes[0, c].set_ylabel(f"|{title.replace(' ', '')}| [dB re 1 {unit}]")
        axes[1, c].set_ylabel("phase [deg]")
        axes[0, c].grid(True, which="both", alpha=0.3)
        axes[1, c].grid(True, which="both", alpha=0.3)
        axes[1, c].set_xlabel("frequency [rad/s]")
    axes[0, 0].legend()
    fig.suptitle("Skyscout: JSBSim linearisation vs identified model (13 m/s, 100 m); inputs in the identified "
                 "model's units: surfaces [rad], throttle thrust [gf]")
    fig.tight_layout()
    return fig


def _doublet_figure(plt, traces: list[dict], units: dict):
    """One row per identification input: the input, then each channel the report scores (NRMSE),
    the JSBSim nonlinear response against the identified model's, as deviations from trim.

    traces: [{"input", "block", "t_s", "u", "jsbsim": {out: (N,)}, "identified": {out: (N,)},
    "nrmse": {out: float}}] in identified.yaml's units."""
    n_cols = 1 + max(len(tr["identified"]) for tr in traces)
    fig, axes = plt.subplots(len(traces), n_cols, figsize=(4 * n_cols, 2.6 * len(traces)), squeeze=False)
    for r, tr in enumerate(traces):
        blk = tr["block"]
        in_unit = dict(units[blk]["inputs"])[tr["input"]]
        ax = axes[r, 0]
        ax.plot(tr["t_s"], tr["u"], color="#1f4e9c", drawstyle="steps-post", label="input")
        ax.set_title(f"{tr['input']} input (Table 4.1)", fontsize=10)
        ax.set_ylabel(f"{_input_words(tr['input'])} [{in_unit}]", fontsize=8)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
        for c, out in enumerate(tr["identified"], start=1):
            ax = axes[r, c]
            ax.plot(tr["t_s"], tr["identified"][out], "k-", lw=1.2, label="identified model")
            ax.plot(tr["t_s"], tr["jsbsim"][out], "r--", lw=1.2, label="JSBSim (nonlinear)")
            e = tr["nrmse"][out]
            ok = "within" if e <= NRMSE_TOL else "OUTSIDE"
            ax.set_title(f"{tr['input']} -> {out}: NRMSE {100 * e:.1f} % ({ok} {100 * NRMSE_TOL:.0f} %)", fontsize=10)
            ax.set_ylabel(f"{out} from trim [{units[blk]['states'][out]}]")
            ax.set_xlabel("time [s]")
            ax.grid(True, alpha=0.3)
        for c in range(1 + len(tr["identified"]), n_cols):
            axes[r, c].set_axis_off()
    axes[0, 1].legend(fontsize=8)
    fig.suptitle("Skyscout identification inputs: JSBSim nonlinear response against the identified model")
    fig.tight_layout()
    return fig


def write_report_json(report: dict, path: Path) -> Path:
    """The report as JSON at path (atomically)."""
    return write_text_atomic(path, json.dumps(report, indent=2))


def _write_plots(lm, idm, traces: list[dict], png: Path) -> list[Path]:
    """The Bode plot at png and the doublet time histories beside it; returns both paths."""
    import matplotlib  # heavy (matplotlib 0.55 s): imported only where it is used

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy (matplotlib 0.55 s): imported only where it is used

    units = model_units()
    png.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for fig, path in ((_bode_figure(plt, lm, idm, units), png),
                      (_doublet_figure(plt, traces, units), doublets_png_path(png))):
        try:
            save_figure_atomic(fig, path, dpi=90)
        finally:
            plt.close(fig)
        written.append(path)
    return written


def jsbsim_linearised_model() -> dict:
    """identified.yaml's document with its A and B replaced by the JSBSim Skyscout's own
    linearisation at the identified trim (identified state order, thesis input units and signs).

    LinearPlant(model=...) then flies JSBSim's linear model through the surrogate's kinematics and
    navigation: set against JSBSim this measures the surrogate's formulation alone, apart from the
    differences between the identified and the JSBSim aircraft (tests/cross)."""

    path = resources.identified_model_path()
    doc = yaml.safe_load(path.read_text())
    idm = fit.load_identified(path)
    plant = JsbsimPlant()
    plant.reset(identified_ic(idm))
    tp = trim_fdm(plant.fdm, TrimTarget(airspeed_mps=idm.airspeed_mps))
    lm = to_thesis_inputs(linearize(plant.fdm, tp), idm.throttle_gf_per_norm, idm.sign)
    doc["source"] = "JSBSim Skyscout linearised at the identified trim (sim.model_id.fidelity.jsbsim_linearised_model)"
    doc["longitudinal"]["A"], doc["longitudinal"]["B"] = lm.A_long.tolist(), lm.B_long.tolist()
    doc["lateral"]["A"], doc["lateral"]["B"] = lm.A_lat.tolist(), lm.B_lat.tolist()
    # its own beta_dot row as the physical one, so either sideslip_row flies JSBSim's model; this
    # section is what `python -m skyscout.sim.model_id.refit --write` stores in identified.yaml
    s = tp.state
    doc[PHYSICAL_SIDESLIP_KEY] = {
        "source": doc["source"], "A": lm.A_lat[0].tolist(), "B": lm.B_lat[0].tolist(),
        "trim": {"airspeed_mps": round(s.airspeed_mps, 6), "alt_m": idm.alt_m,
                 "alpha_rad": round(s.alpha_rad, 6), "pitch_rad": round(s.pitch_rad, 6)}}
    return doc


def _surrogate_row(lm) -> dict:
    """Which beta_dot row the linear surrogate flies by default, and whether the stored physical
    row (identified.yaml physical_sideslip_row) is this linearisation's."""


    default = inspect.signature(LinearPlant).parameters["sideslip_row"].default
    path = resources.identified_model_path()
    try:
        a, b = sideslip_equation(yaml.safe_load(path.read_text()), "physical", path)
        diff = float(max(np.max(np.abs(a - lm.A_lat[0])), np.max(np.abs(b - lm.B_lat[0]))))
    except ValueError:
        a = b = None
        diff = None
    return {"sideslip_row": default, "stored_A": None if a is None else a.tolist(),
            "stored_B": None if b is None else b.tolist(), "jsbsim_A": lm.A_lat[0].tolist(),
            "jsbsim_B": lm.B_lat[0].tolist(), "stored_max_abs_diff": diff, "regenerate": REGENERATE_CMD}


def surrogate_modes(mi: fit.Modes) -> list[dict]:
    """The five modes of every linear surrogate sim.plants.linear can fly, against the identified
    model's: LinearPlant with each of its sideslip rows (SIDESLIP_ROWS; the default one marked) and
    LinearPlant flying JSBSim's own linearisation (jsbsim_linearised_model). Read from each plant's
    A matrices (a_lon, a_lat), so however the surrogate is built this is what it flies."""
    default = inspect.signature(LinearPlant).parameters["sideslip_row"].default
    makers = [(f"LinearPlant(sideslip_row={r!r})", r == default, False, (lambda r=r: LinearPlant(sideslip_row=r)))
              for r in SIDESLIP_ROWS]
    makers.append(("LinearPlant(model=jsbsim_linearised_model())", False, True,
                   lambda: LinearPlant(model=jsbsim_linearised_model())))
    out = []
    for name, is_default, is_jsbsim, make in makers:
        try:
            plant = make()
        except (ValueError, KeyError) as e:  # e.g. identified.yaml without the row this surrogate needs
            out.append({"surrogate": name, "default": is_default, "error": str(e), "modes": []})
            continue
        m = fit.modes(np.asarray(plant.a_lon, float), np.asarray(plant.a_lat, float))
        out.append({"surrogate": name, "default": is_default, "error": "",
                    "modes": _mode_rows(m, mi, exempt_documented=is_jsbsim)})
    return out


def apply_bands(report: dict, bands: list[tuple[str, float, float]]) -> dict:
    """The report with the performance rows named in bands judged against those bands instead
    (the override is recorded in the row). A name that matches no row raises ValueError."""
    rows = {r["name"]: r for r in report["performance"]}
    for name, lo, hi in bands:
        if name not in rows:
            raise ValueError(f"no performance row named {name!r} (rows: {', '.join(rows)})")
        r = rows[name]
        r.update(lower=lo, upper=hi, ok=bool(lo <= r["value"] <= hi), source=f"--band override ({r['source']})")
    return report


def strict_failures(report: dict) -> tuple[list[str], list[str]]:
    """(rows outside their band and not exempt, rows outside their band but documented as
    unmatchable): one line each. `skyscout fidelity --strict` exits 1 when the first is not empty."""
    fail, exempt = [], []

    def judge(label: str, ok: bool, is_exempt: bool, why: str):
        if ok:
            return
        (exempt if is_exempt else fail).append(f"{label}" + (f": {why}" if why else ""))

    for r in report["modes"]:
        judge(f"JSBSim mode {r['mode']} {r['quantity']}", r["ok"], r.get("exempt", False), r.get("why", ""))
    for r in report["derivatives"]:
        judge(f"derivative {r['name']}", r["ok"], bool(r["why"]), r["why"])
    for r in report["doublets"]:
        judge(f"doublet {r['input']} -> {r['channel']}", r["ok"], bool(r["why"]), r["why"])
    for r in report["bounds"]:
        judge(f"coefficient {r['name']} inside its bound", r["inside"], False, "")
    for r in report["performance"]:
        judge(f"performance {r['name']}", r["ok"], r["exempt"], r["why"])
    for sg in report["surrogates"]:
        if sg["error"]:
            fail.append(f"surrogate {sg['surrogate']}: cannot be built: {sg['error']}")
        for r in sg["modes"]:
            judge(f"surrogate {sg['surrogate']} mode {r['mode']} {r['quantity']}", r["ok"], r.get("exempt", False),
                  r.get("why", ""))
    return fail, exempt


def run(json_out: Path | None = None, png_out: Path | None = None,
        bands: list[tuple[str, float, float]] | None = None) -> dict:
    """Compare JSBSim with the identified model; return the report (and write JSON/PNG if asked)."""
    idm = fit.load_identified()
    plant = JsbsimPlant()
    plant.reset(identified_ic(idm))
    fdm = plant.fdm
    tp = trim_fdm(fdm, TrimTarget(airspeed_mps=idm.airspeed_mps))
    lm_proj = linearize(fdm, tp)
    lm = to_thesis_inputs(lm_proj, idm.throttle_gf_per_norm, idm.sign)
    # the analytic model the fit runs on (sim/model_id/fit.py) against JSBSim's own linearisation
    an = fit.linear_model(fit.read_xml_params(), fit.Airframe(), idm.airspeed_mps)
    lin_check = max(float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))
                    for a, b in ((an[0], lm_proj.A_long), (an[2], lm_proj.A_lat),
                                 (an[1], lm_proj.B_long), (an[3], lm_proj.B_lat)))
    # judged: the short period and phugoid with the propeller's rpm as a state (as JSBSim flies
    # them), lateral modes from JSBSim's linearisation; shown: the modes at the quasi-steady rpm
    a5, _ = fit.longitudinal_model_with_rpm(fit.read_xml_params(), fit.Airframe(), idm.airspeed_mps, an[4])
    m = fit.modes(a5, lm.A_lat)
    mi = fit.modes(idm.A_long, idm.A_lat)
    qs = fit.modes(lm.A_long, lm.A_lat)
    quasi_steady = {"short_period": {"wn_radps": qs.sp_wn, "zeta": qs.sp_zeta},
                 "phugoid": {"wn_radps": qs.ph_wn, "zeta": qs.ph_zeta}, "rpm_tau_s": float(-1.0 / a5[4, 4])}
    derivs = []
    for name in fit.DERIVS:
        v = fit.derivative_value(name, lm.A_long, lm.B_long, lm.A_lat, lm.B_lat)
        vi = fit.derivative_value(name, idm.A_long, idm.B_long, idm.A_lat, idm.B_lat)
        blk, i, j, mat = fit.DERIVS[name]
        derivs.append({"name": name, "jsbsim": v, "identified": vi, "error_rel": (v - vi) / abs(vi),
                       "ok": bool(abs(v - vi) <= DERIV_TOL_REL * abs(vi)),
                       "why": UNMATCHABLE.get((blk, mat, i, j), "")})
    doublets, traces = [], []
    for d in fit.DOUBLETS:
        resp = _fly_doublet(d, idm)
        A, B = (idm.A_long, idm.B_long) if d.block == "long" else (idm.A_lat, idm.B_lat)
        t, xref = fit.linear_response(A, B, d)
        traces.append({"input": d.name, "block": d.block, "t_s": t, "u": fit.doublet_input(d, t),
                       "jsbsim": {o: resp[o] for o in d.outputs},
                       "identified": {o: xref[:, fit._OUT_INDEX[d.block][o]] for o in d.outputs},
                       "nrmse": {o: fit.nrmse(resp[o], xref[:, fit._OUT_INDEX[d.block][o]]) for o in d.outputs}})
        for o in d.outputs:
            e = fit.nrmse(resp[o], xref[:, fit._OUT_INDEX[d.block][o]])
            doublets.append({"input": d.name, "channel": o, "nrmse": e, "ok": bool(e <= NRMSE_TOL),
                             "why": DOUBLET_NOTES.get(d.name, "") if e > NRMSE_TOL else "",
                             "peak_identified": float(np.max(np.abs(xref[:, fit._OUT_INDEX[d.block][o]]))),
                             "peak_jsbsim": float(np.max(np.abs(resp[o])))})
    s, c = tp.state, tp.controls
    report = {
        "surrogate": _surrogate_row(lm),
        "trim": {"airspeed_mps": s.airspeed_mps, "alt_m": idm.alt_m, "alpha_rad": s.alpha_rad,
                 "pitch_rad": s.pitch_rad, "throttle_norm": c.throttle_norm,
                 "elevator_rad": tp.cmd.elevator_rad, "max_residual": float(np.max(np.abs(tp.residual)))},
        "linearisation_check_rel": lin_check,
        "modes": _mode_rows(m, mi),
        "modes_quasi_steady": quasi_steady,
        "derivatives": derivs,
        "entries": _entries(lm, idm),
        "doublets": doublets,
        "bounds": _bounds_rows(),
        "performance": performance.measure(),
        "surrogates": surrogate_modes(mi),
        "matrices": {"A_long": lm.A_long.tolist(), "B_long": lm.B_long.tolist(),
                     "A_lat": lm.A_lat.tolist(), "B_lat": lm.B_lat.tolist(),
                     "state_long": list(LONG_STATES), "state_lat": list(LAT_STATES),
                     "inputs_long": ["throttle_gf", "elevator_rad"],
                     "inputs_lat": ["aileron_rad_thesis", "rudder_rad"]},
    }
    apply_bands(report, bands or [])
    fail, exempt = strict_failures(report)
    report["summary"] = {
        "outside": fail, "outside_exempt": exempt,
        "performance_ok": sum(r["ok"] for r in report["performance"]), "performance_total": len(report["performance"]),
        "modes_ok": sum(r["ok"] for r in report["modes"]), "modes_total": len(report["modes"]),
        "derivatives_ok": sum(r["ok"] for r in derivs), "derivatives_total": len(derivs),
        "doublets_ok": sum(r["ok"] for r in doublets), "doublets_total": len(doublets),
        "bounds_inside": sum(r["inside"] for r in report["bounds"]), "bounds_total": len(report["bounds"]),
        "on_bound": [r["name"] for r in report["bounds"] if r["on_bound"]],
    }
    if png_out is not None:
        report["plots"] = {"bode": str(png_out), "doublets": str(doublets_png_path(Path(png_out)))}
    if json_out is not None:
        write_report_json(report, Path(json_out))
    if png_out is not None:
        _write_plots(lm, idm, traces, Path(png_out))
    return report


def format_table(report: dict) -> str:
    """The human-readable fidelity tables: modes, derivatives, entries, doublets, bounds."""
    L = []
    t = report["trim"]
    L.append(f"Trim: {t['airspeed_mps']:.2f} m/s at {t['alt_m']:.0f} m, alpha {math.degrees(t['alpha_rad']):.2f} deg, "
             f"throttle {t['throttle_norm']:.3f}, elevator {math.degrees(t['elevator_rad']):.2f} deg, "
             f"residual {t['max_residual']:.1e}; the fit's analytic model vs this linearisation "
             f"{report['linearisation_check_rel']:.1e} (rel)")
    L.append("")
    L.append("Modes                          JSBSim  identified   error     tol    ok")
    for r in report["modes"]:
        err = f"{r['error']:+.3f}" if r["quantity"] == "zeta" else f"{100 * r['error']:+.1f}%"
        tau = (f"   (tau {r['tau_s_jsbsim']:.3f} s vs {r['tau_s_identified']:.3f} s)" if "tau_s_jsbsim" in r else "")
        L.append(f"  {r['mode']:16s} {r['quantity']:11s} {r['jsbsim']:7.3f} {r['identified']:9.3f} {err:>9s} "
                 f"{r['tolerance']:>7s}  {'yes' if r['ok'] else ('exempt' if r['exempt'] else 'NO')}{tau}"
                 + (f"   <- {r['why']}" if r["why"] else ""))
    if "modes_quasi_steady" in report:
        mr, mi = report["modes_quasi_steady"], {(r["mode"], r["quantity"]): r["identified"] for r in report["modes"]}
        parts = []
        for k in ("short_period", "phugoid"):
            v = mr[k]
            parts.append(f"{k.replace('_', ' ')} wn {v['wn_radps']:.3f} "
                         f"({100 * (v['wn_radps'] / mi[(k, 'wn_radps')] - 1):+.1f}%) zeta {v['zeta']:.3f} "
                         f"({v['zeta'] - mi[(k, 'zeta')]:+.3f})")
        L.append(f"  short period and phugoid above: with the propeller's rpm as a state (its lag "
                 f"{mr['rpm_tau_s']:.2f} s), as JSBSim flies them (sim/model_id/fit.py longitudinal_model_with_rpm)")
        L.append("  at the quasi-steady rpm (JSBSim's linearisation; shown, not judged): " + ", ".join(parts))
    L.append("")
    L.append("Moment-row derivatives (thesis units/signs)  JSBSim  identified  error   ok")
    for r in report["derivatives"]:
        L.append(f"  {r['name']:8s} {r['jsbsim']:10.3f} {r['identified']:10.3f} {100 * r['error_rel']:+7.1f}%  "
                 f"{'yes' if r['ok'] else 'NO'}" + (f"   <- {r['why']}" if (r['why'] and not r['ok']) else ""))
    L.append("")
    L.append("Matrix entries (SI, thesis inputs; * = no rigid body with physical coefficients matches it)")
    for blk in ("long", "lat"):
        for mat in ("A", "B"):
            rows = [e for e in report["entries"] if e["block"] == blk and e["matrix"] == mat]
            L.append(f"  {mat}_{blk}:")
            for e in rows:
                flag = "*" if e["unmatchable"] else " "
                L.append(f"   {flag} {e['row']:>11s} / {e['col']:<11s} {e['jsbsim']:10.4f} {e['identified']:10.4f}"
                         + (f"   {e['why']}" if e["unmatchable"] else ""))
    L.append("")
    L.append("3-2-1-1 / doublet responses (thesis Table 4.1), NRMSE over 10 s, JSBSim nonlinear vs identified")
    for r in report["doublets"]:
        L.append(
            f"  {r['input']:8s} -> {r['channel']:5s} {100 * r['nrmse']:5.1f}%   (peak id {r['peak_identified']:.3f}, "
            f"JSBSim {r['peak_jsbsim']:.3f})  {'yes' if r['ok'] else 'NO'}"
        )
    whys = sorted({(r["input"], r["why"]) for r in report["doublets"] if r["why"]})
    for inp, why in whys:
        L.append(f"    {inp}: {why}")
    L.append("")
    L.append("Fitted coefficients and their physical bounds (sim/model_id/fit.py BOUNDS has the sources)")
    for r in report["bounds"]:
        flag = "on bound" if r["on_bound"] else ("OUTSIDE" if not r["inside"] else "")
        L.append(f"  {r['name']:9s} {r['value']:9.4f}  [{r['lower']:8.3f}, {r['upper']:8.3f}]  {flag}")
    L.append("")
    sg = report["surrogate"]
    L.append(
        f"Linear surrogate (sim.plants.linear.plant.LinearPlant): flies the {sg['sideslip_row']} sideslip row "
        "by default: d(beta)/dt of A_lat and B_lat as the JSBSim column above, every other row as the "
        "identified column (sideslip_row='identified' flies the identified d(beta)/dt row too)"
    )
    if sg["stored_max_abs_diff"] is None:
        L.append(f"  identified.yaml has no physical_sideslip_row: regenerate it with `{sg['regenerate']}`")
    else:
        stale = sg["stored_max_abs_diff"] > 1e-6  # the file keeps 8 significant digits of O(1) entries
        L.append(
            f"  physical row (identified.yaml physical_sideslip_row) A {' '.join(f'{v:.4f}' for v in sg['stored_A'])}, "
            f"B {' '.join(f'{v:.4f}' for v in sg['stored_B'])}; against this linearisation max |diff| "
            f"{sg['stored_max_abs_diff']:.1e}" + (f"  STALE: run `{sg['regenerate']}`" if stale else "")
        )
    L.append("")
    L.append("Performance (JSBSim, level trims at 100 m; --strict judges every row against its band)")
    L.append(f"  {'figure':42s} {'value':>9s}  {'band':>19s} {'unit':4s} ok   source")
    for r in report["performance"]:
        ok = "yes" if r["ok"] else ("exempt" if r["exempt"] else "NO")
        L.append(f"  {r['name']:42s} {r['value']:9.3f}  [{r['lower']:8.3f}, {r['upper']:8.3f}] {r['unit']:4s} "
                 f"{ok:4s} {r['source']}")
        extra = {k: v for k, v in r.items() if k not in ("name", "value", "lower", "upper", "unit", "source", "ok",
                                                          "exempt", "why")}
        if extra:
            L.append("      " + ", ".join(f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}"
                                          for k, v in extra.items()))
        if r["exempt"] and not r["ok"]:
            L.append(f"      exempt: {r['why']}")
    L.append("")
    L.append("Linear surrogates (sim.plants.linear): modes of the A matrices each one flies, against the identified")
    for sg in report["surrogates"]:
        L.append(f"  {sg['surrogate']}" + ("  [default]" if sg["default"] else ""))
        if sg["error"]:
            L.append(f"    cannot be built: {sg['error']}")
        for r in sg["modes"]:
            err = f"{r['error']:+.3f}" if r["quantity"] == "zeta" else f"{100 * r['error']:+.1f}%"
            ok = "yes" if r["ok"] else ("exempt" if r.get("exempt") else "NO")
            L.append(f"    {r['mode']:16s} {r['quantity']:11s} {r['jsbsim']:7.3f} {r['identified']:9.3f} {err:>9s} "
                     f"{r['tolerance']:>7s}  {ok}")
    L.append("")
    sm = report["summary"]
    L.append(
        f"Bounds: {sm['bounds_inside']}/{sm['bounds_total']} coefficients inside their physical bounds; "
        f"on a bound: {', '.join(sm['on_bound']) or 'none'}"
    )
    L.append(
        f"Summary: modes {sm['modes_ok']}/{sm['modes_total']}, "
        f"derivatives {sm['derivatives_ok']}/{sm['derivatives_total']}, "
        f"doublet channels {sm['doublets_ok']}/{sm['doublets_total']}, "
        f"performance {sm['performance_ok']}/{sm['performance_total']} within target"
    )
    L.append(f"Strict (--strict): {len(sm['outside'])} row(s) outside their band"
             + (":" if sm["outside"] else ""))
    L.extend(f"  OUTSIDE {x}" for x in sm["outside"])
    if sm["outside_exempt"]:
        L.append(f"  {len(sm['outside_exempt'])} more outside but exempt (documented as unmatchable; shown, "
                 "not judged):")
        L.extend(f"  exempt  {x}" for x in sm["outside_exempt"])
    if report.get("plots"):
        L.append(f"Plots: Bode {report['plots']['bode']}, doublet time histories {report['plots']['doublets']}")
    return "\n".join(L)
