"""The maintenance tool that re-fits the JSBSim Skyscout and rewrites what depends on the fit.

`python -m skyscout.sim.model_id.refit` runs the fit (sim.model_id.fit) and prints it; with
--write it writes the fitted coefficients into skyscout.xml and refreshes identified.yaml's
jsbsim_trim and physical_sideslip_row blocks (the fitted aircraft's trim and sideslip row, which
the linear surrogate reads), leaving every other line of identified.yaml as it was.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import yaml

from skyscout.sim.core import resources
from skyscout.sim.core.files import write_text_atomic
from skyscout.sim.core.plant import InitialCondition
from skyscout.sim.model_id.fidelity import jsbsim_linearised_model
from skyscout.sim.model_id.fit import _xml_path, fit, load_identified, read_xml_params, summary, write_xml_params
from skyscout.sim.plants.jsbsim.plant import JsbsimPlant
from skyscout.sim.plants.linear.plant import PHYSICAL_SIDESLIP_KEY


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Fit skyscout.xml to the identified linear model.")
    ap.add_argument("--write", action="store_true", help="write the fitted values into skyscout.xml")
    ap.add_argument("--max-nfev", type=int, default=400)
    a = ap.parse_args(argv)
    print("start:\n" + summary(read_xml_params()))
    p, res = fit(max_nfev=a.max_nfev)
    print(f"\nfit: cost {res.cost:.3f}, {res.nfev} evaluations, status {res.status}\n" + summary(p))
    if a.write:
        write_xml_params(p)
        print("written to", _xml_path())
        trim = write_identified_trim()
        print("JSBSim trim written to identified.yaml jsbsim_trim:", trim)
        row = write_physical_sideslip_row()
        print("JSBSim beta_dot row written to identified.yaml physical_sideslip_row: A", row["A"], "B", row["B"])
    return 0


_TRIM_BEGIN = "# jsbsim_trim: written by `python -m skyscout.sim.model_id.refit --write`"


def jsbsim_trim_at_identified_point() -> dict[str, float]:
    """The fitted JSBSim model's trim at the identified trim point (alpha, pitch [rad], throttle,
    elevator [rad]), so that the linear surrogate can report the same absolute levels, and its
    measured 1 g stall speed [m/s] (JsbsimPlant.stall_airspeed_mps), where the surrogate's flights
    end `envelope`."""
    idm = load_identified()
    plant = JsbsimPlant()
    s = plant.reset(InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=idm.alt_m, heading_rad=0.0,
                                     airspeed_mps=idm.airspeed_mps))
    c = plant.trim_cmd()
    return {"alpha_rad": round(s.alpha_rad, 6), "pitch_rad": round(s.pitch_rad, 6),
            "throttle_norm": round(c.throttle_norm, 6), "elevator_rad": round(c.elevator_rad, 6),
            "stall_airspeed_mps": round(plant.stall_airspeed_mps, 4)}


def _replace_block(text: str, begin: str, key: str, block: str) -> str:
    """text with the block that opens with the comment line `begin` (its comment lines, the
    top-level `key:` line and that key's indented lines) replaced by block, or block appended
    when there is none; every other line stays as it was."""
    lines = text.splitlines(keepends=True)
    i = next((n for n, ln in enumerate(lines) if ln.startswith(begin)), None)
    if i is None:
        return (text.rstrip("\n") + "\n" if text.strip() else "") + block
    j = next(n for n in range(i, len(lines)) if lines[n].startswith(f"{key}:"))
    k = j + 1
    while k < len(lines) and lines[k][:1] in (" ", "\t"):
        k += 1
    return "".join(lines[:i]) + block + "".join(lines[k:])


def write_identified_trim(path: Path | None = None) -> dict[str, float]:
    """Add (or refresh) the jsbsim_trim block of identified.yaml; nothing else changes."""
    path = path or resources.identified_model_path()
    t = jsbsim_trim_at_identified_point()
    block = (f"{_TRIM_BEGIN} (the fitted JSBSim Skyscout's\n"
             "# trim at the trim point above, for plants that report absolute attitude and command levels)\n"
             "jsbsim_trim:\n" + "".join(f"  {k}: {v}\n" for k, v in t.items()))
    write_text_atomic(path, _replace_block(Path(path).read_text(), _TRIM_BEGIN, "jsbsim_trim", block))
    return t


_FD_NOISE = 1e-9  # sim.plants.jsbsim.linearize steps of 1e-4 with ~1e-12 rounding in the accelerations: ~1e-8 relative
_SIDESLIP_BEGIN = "# physical_sideslip_row: written by `python -m skyscout.sim.model_id.refit --write`"


def _yaml_float(v: float) -> str:
    """v to 8 significant digits as a YAML float (PyYAML reads '1e-05' as a string; -0 as 0)."""
    t = f"{float(v) + 0.0:.8g}"
    mant, _, exp = t.partition("e")
    if "." not in mant and mant not in ("nan", "inf", "-inf"):
        mant += ".0"
    return mant + ("e" + exp if exp else "")


def write_physical_sideslip_row(path: Path | None = None) -> dict:
    """Add (or refresh) identified.yaml's physical_sideslip_row: the beta_dot row (lateral A row 0,
    B row 0 in the thesis's inputs) of the fitted JSBSim Skyscout linearised at the identified
    trim (sim.model_id.fidelity.jsbsim_linearised_model), which sim.plants.linear.plant.LinearPlant flies by
    default instead of the identified row. Nothing else in the file changes (checked)."""
    key = PHYSICAL_SIDESLIP_KEY
    path = path or resources.identified_model_path()
    row = dict(jsbsim_linearised_model()[key])
    # entries the model has none of (no aileron side force) come out of the finite differences as
    # ~1e-15 rounding: stored as 0 so that the file does not change with the machine's last bits
    for k in ("A", "B"):
        row[k] = [0.0 if abs(v) < _FD_NOISE else float(v) for v in row[k]]
    tr = row["trim"]
    block = (
        f"{_SIDESLIP_BEGIN} from the fitted JSBSim\n"
        "# Skyscout (sim.model_id.fidelity.jsbsim_linearised_model(): skyscout.xml trimmed wings level at the"
        " trim point\n"
        "# above and linearised by finite differences, sim.plants.jsbsim.linearize). The beta_dot (side-force)"
        " row over the\n"
        "# lateral states [beta, phi, p, r] (A) and the thesis's inputs [aileron (thesis sign), rudder] (B),\n"
        "# which sim.plants.linear.plant.LinearPlant flies by default (sideslip_row='physical') instead of row 0 of\n"
        "# lateral A and B above: that row is one no rigid aircraft has (sim.model_id.fidelity.UNMATCHABLE)."
        " The other\n"
        "# rows (moments, phi) and the longitudinal model stay as identified.\n"
        f"{key}:\n"
        f'  source: "{row["source"]}"\n'
        f"  trim: {{airspeed_mps: {_yaml_float(tr['airspeed_mps'])}, alt_m: {_yaml_float(tr['alt_m'])}, "
        f"alpha_rad: {_yaml_float(tr['alpha_rad'])}, pitch_rad: {_yaml_float(tr['pitch_rad'])}}}\n"
        f"  A: [{', '.join(_yaml_float(v) for v in row['A'])}]  # d(beta)/dt per beta, phi [1/s]; per p, r [-]\n"
        f"  B: [{', '.join(_yaml_float(v) for v in row['B'])}]  # d(beta)/dt per aileron, rudder [1/s per rad]\n"
    )
    old = Path(path).read_text()
    new = _replace_block(old, _SIDESLIP_BEGIN, key, block)
    before, after = yaml.safe_load(old), yaml.safe_load(new)
    written = after.pop(key)
    before.pop(key, None)
    if before != after:
        raise RuntimeError(f"{path}: writing {key} would change other content; not written")
    for k in ("A", "B"):
        if not np.allclose(written[k], row[k], rtol=1e-7, atol=1e-12):
            raise RuntimeError(f"{path}: {key}.{k} does not read back as written")
    write_text_atomic(path, new)
    return {"A": [float(v) for v in written["A"]], "B": [float(v) for v in written["B"]], "trim": written["trim"]}


if __name__ == "__main__":
    raise SystemExit(main())
