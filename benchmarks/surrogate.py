"""The linear surrogate against the identified model and against JSBSim (issue 14, item 5): prints

1. the surrogate's five modes (sim.plants.linear.plant.surrogate_matrices, sim.model_id.fit.modes)
   against identified.yaml's, for each sideslip_row the plant offers and for the kinematic
   corrections the issue allows (what-if rows, not plants one can fly): the targets are 10 % in
   frequency / inverse time constant and 0.05 in damping;
2. per shipped scenario (scenarios/*.yaml, each flown as shipped, seed as in the file) the
   cross-track error RMS and max [m] on JSBSim and on the surrogate (each sideslip_row), and the
   ratio surrogate / JSBSim: the target is within 20 % (0.80..1.20).

JSBSim is the aircraft in aircraft/skyscout as it is now: re-run this after the airframe changes
(and after `python -m skyscout.sim.model_id.refit --write` refreshes identified.yaml's
physical_sideslip_row from it). Scenarios without a cross-track error (mission 1) are left out.
--fitted adds the JSBSim aircraft's own linearisation (every row, not only the sideslip one) as a
surrogate, for comparison: it is the fitted model, not the identified one.
Run: python benchmarks/surrogate.py [--rows physical identified] [--what-if] [--fitted] [--scenarios NAME ...]
"""

from __future__ import annotations

import argparse
import copy
import math
import sys
from pathlib import Path

# keep this folder off the import path (benchmarks/gnc.py, sim.py shadow the packages)
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

ROOT = Path(__file__).resolve().parent.parent
G_MPS2 = 9.80665
MODE_KEYS = (("short_period", "wn_radps", "SP wn"), ("short_period", "zeta", "SP zeta"),
             ("phugoid", "wn_radps", "Ph wn"), ("phugoid", "zeta", "Ph zeta"),
             ("roll_subsidence", "inv_tau_1ps", "roll 1/tau"), ("dutch_roll", "wn_radps", "DR wn"),
             ("dutch_roll", "zeta", "DR zeta"), ("spiral", "inv_tau_1ps", "spiral 1/tau"))
XTE_RATIO_BAND = (0.8, 1.2)


def _what_if_rows(model: dict) -> dict[str, tuple]:
    """(A_lat, B_lat) in thesis units with only the kinematic terms of the issue corrected, at the
    fitted trim (identified.yaml trim.airspeed_mps, jsbsim_trim alpha_rad / pitch_rad): beta_dot's
    gravity term g cos(theta0) / V0 and yaw-rate coupling p sin(alpha0) - r cos(alpha0), and the
    linearised Euler phi_dot = p + tan(theta0) r (Etkin & Reid, Dynamics of Flight, ch. 4)."""
    from skyscout.sim.plants.linear.plant import surrogate_matrices

    v0 = float(model["trim"]["airspeed_mps"])
    a0, t0 = float(model["jsbsim_trim"]["alpha_rad"]), float(model["jsbsim_trim"]["pitch_rad"])
    euler_phi = [0.0, 0.0, 1.0, math.tan(t0)]
    out = {}
    for row in ("identified", "physical"):
        m = surrogate_matrices(row)
        a = m["A_lat"].copy()
        a[1] = euler_phi
        out[f"{row} + Euler phi row"] = (a, m["B_lat"])
    m = surrogate_matrices("identified")
    k = m["A_lat"].copy()
    k[0, 1:] = [G_MPS2 * math.cos(t0) / v0, math.sin(a0), -math.cos(a0)]  # Y_beta = 0 as identified
    out["identified, kinematic beta terms"] = (k, m["B_lat"])
    ke = k.copy()
    ke[1] = euler_phi
    out["identified, kinematic beta + Euler phi"] = (ke, m["B_lat"])
    return out


def _what_if_model(model: dict, a_lat, b_lat) -> dict:
    """identified.yaml's document with this lateral model (flown with sideslip_row='identified')."""
    doc = copy.deepcopy(model)
    doc["lateral"]["A"], doc["lateral"]["B"] = a_lat.tolist(), b_lat.tolist()
    return doc


def _fitted_model() -> dict:
    """The JSBSim Skyscout linearised at the identified trim, every row (runs JSBSim): the surrogate
    a LinearPlant(model=...) of it would be (sim.model_id.fidelity.jsbsim_linearised_model)."""
    from skyscout.sim.model_id.fidelity import jsbsim_linearised_model

    return jsbsim_linearised_model()


def mode_table(rows: list[str], what_if: bool, fitted: dict | None = None) -> list[str]:
    from skyscout.sim.model_id import fit
    from skyscout.sim.plants.linear.plant import _IDENTIFIED_YAML, _load_model, surrogate_matrices

    model = _load_model(_IDENTIFIED_YAML)
    ident = model["modes"]
    cases = {f"surrogate {r}": surrogate_matrices(r) for r in rows}
    a_long = next(iter(cases.values()))["A_long"] if cases else surrogate_matrices("identified")["A_long"]
    mats = {k: (m["A_long"], m["A_lat"]) for k, m in cases.items()}
    if what_if:
        mats.update({f"what-if: {k}": (a_long, a) for k, (a, _) in _what_if_rows(model).items()})
    if fitted is not None:
        f = surrogate_matrices("identified", model=fitted)
        mats["fitted JSBSim linearisation (all rows)"] = (f["A_long"], f["A_lat"])
    lines = ["Surrogate modes against identified.yaml (targets: 10 % in wn and 1/tau, 0.05 in zeta)",
             f"{'model':52s}" + "".join(f"{label:>14s}" for *_, label in MODE_KEYS) + "  within"]
    lines.append(f"{'identified (identified.yaml modes)':52s}"
                 + "".join(f"{ident[m][q]:14.3f}" for m, q, _ in MODE_KEYS))
    for name, (al, at) in mats.items():
        md = fit.modes(al, at).as_dict()
        cells, ok = [], True
        for m, q, _ in MODE_KEYS:
            v, ref = md[m][q], float(ident[m][q])
            if q == "zeta":
                dev, bad = f"{v - ref:+.2f}", abs(v - ref) > 0.05 + 0.005  # identified.yaml keeps 2 decimals
            else:
                dev, bad = f"{100 * (v / ref - 1):+.0f}%", abs(v / ref - 1) > 0.10 + 0.005 / ref
            ok &= not bad
            cells.append(f"{v:7.3f}{dev:>6s}{'!' if bad else ' '}")
        lines.append(f"{name:52s}" + "".join(cells) + ("  yes" if ok else "  NO"))
    lines.append("(! outside its target; deviation after each value)")
    return lines


def _xte(sc, plant: str, model: dict | None = None) -> tuple[float, float]:
    """XTE RMS and max [m] of sc flown on plant, or on a LinearPlant of model (a what-if)."""
    from skyscout.sim.flight.fly import FlightResult, finish_flight, fly_scenario, prepare_flight
    from skyscout.sim.loop.closed_loop import run
    from skyscout.sim.plants.linear.plant import LinearPlant

    if model is None:
        m = fly_scenario(sc, plant=plant).metrics
    else:
        prep = prepare_flight(sc, "linear")
        if isinstance(prep, FlightResult):
            m = prep.metrics
        else:
            out = run(LinearPlant(model=model, sideslip_row="identified"), prep.setup, prep.wind, prep.sensors)
            m = finish_flight(prep, out).metrics
    return float(m.get("xte_rms_m", math.nan)), float(m.get("xte_max_m", math.nan))


def xte_table(rows: list[str], names: list[str] | None, what_if: bool, fitted: dict | None = None) -> list[str]:
    from skyscout.sim.config.scenario import load_scenario
    from skyscout.sim.plants.linear.plant import _IDENTIFIED_YAML, _load_model

    model = _load_model(_IDENTIFIED_YAML)
    cases: dict[str, dict | None] = {r: None for r in rows}
    if what_if:
        whatifs = _what_if_rows(model).values()
        cases.update({f"w{i}": _what_if_model(model, a, b) for i, (a, b) in enumerate(whatifs, 1)})
    if fitted is not None:
        cases["fitted"] = fitted

    files = sorted((ROOT / "scenarios").glob("*.yaml"))
    if names:
        files = [f for f in files if f.stem in names]
    head = f"{'scenario':28s}{'JSBSim rms':>11s}{'max':>8s}"
    for r in cases:
        head += f"  | {r[:11] + ' rms':>15s}{'max':>8s}{'rms x':>7s}{'max x':>7s}"
    lines = ["Cross-track error [m] per shipped scenario, surrogate / JSBSim (target 0.80..1.20)", head]
    worst = {r: 0.0 for r in cases}
    for f in files:
        sc = load_scenario(f)
        jr, jm = _xte(sc, "jsbsim")
        if not math.isfinite(jr):
            continue
        line = f"{f.stem:28s}{jr:11.2f}{jm:8.2f}"
        for r, doc in cases.items():
            lr, lm = _xte(sc if doc is not None else sc.with_overrides({"linear_sideslip_row": r}), "linear", doc)
            xr, xm = lr / jr, lm / jm
            worst[r] = max(worst[r], abs(xr - 1.0), abs(xm - 1.0))
            flag = "" if all(XTE_RATIO_BAND[0] <= x <= XTE_RATIO_BAND[1] for x in (xr, xm)) else " !"
            line += f"  | {lr:15.2f}{lm:8.2f}{xr:7.2f}{xm:7.2f}{flag}"
        lines.append(line)
    lines.append("largest |ratio - 1| over RMS and max: " + ", ".join(f"{r} {w:.2f}" for r, w in worst.items()))
    if what_if:
        lines.append("what-ifs: " + "; ".join(f"w{i} {k}" for i, k in enumerate(_what_if_rows(model), 1)))
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", nargs="+", default=["physical", "identified"], help="sideslip_row values to fly")
    ap.add_argument("--what-if", action="store_true", help="also the modes with only the kinematic terms corrected")
    ap.add_argument("--fitted", action="store_true",
                    help="also the JSBSim aircraft's own linearisation, every row (not the identified model)")
    ap.add_argument("--scenarios", nargs="+", default=None, help="scenario names (default: every shipped one)")
    ap.add_argument("--modes-only", action="store_true", help="print the mode table only (no flights)")
    a = ap.parse_args(argv)
    fitted = _fitted_model() if a.fitted else None
    print("\n".join(mode_table(a.rows, a.what_if, fitted)))
    if not a.modes_only:
        print()
        print("\n".join(xte_table(a.rows, a.scenarios, a.what_if, fitted)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
