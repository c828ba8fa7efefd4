"""The fitted JSBSim Skyscout against the identified model: linearisation, modes, derivatives,
bounds, doublets; the analytic fit model against JSBSim's own linearisation."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

jsbsim = pytest.importorskip("jsbsim")

from skyscout.sim.core import resources  # noqa: E402
from skyscout.sim.core.plant import InitialCondition  # noqa: E402
from skyscout.sim.model_id import fidelity, fit, refit  # noqa: E402
from skyscout.sim.plants.jsbsim.linearize import linearize, to_thesis_inputs  # noqa: E402
from skyscout.sim.plants.jsbsim.plant import JsbsimPlant  # noqa: E402
from skyscout.sim.plants.jsbsim.properties import PROPS  # noqa: E402
from skyscout.sim.plants.jsbsim.trim import TrimError, TrimTarget, trim_fdm  # noqa: E402

pytestmark = pytest.mark.jsbsim


@pytest.fixture(scope="module")
def trimmed():
    idm = fit.load_identified()
    p = JsbsimPlant()
    p.reset(fidelity.identified_ic(idm))
    tp = trim_fdm(p.fdm, TrimTarget(idm.airspeed_mps))
    lm = linearize(p.fdm, tp)
    return idm, p, tp, lm


def test_analytic_fit_model_matches_jsbsim_linearisation(trimmed):
    """The fit runs on the analytic model: it must be the XML's physics (5e-4 of the largest
    entry: JSBSim's atmosphere and gravity differ from the analytic constants by ~1e-4)."""
    idm, _, tp, lm = trimmed
    Al, Bl, At, Bt, t = fit.linear_model(fit.read_xml_params(), fit.Airframe(), idm.airspeed_mps)
    assert t.alpha_rad == pytest.approx(tp.state.alpha_rad, abs=1e-4)
    assert t.throttle_norm == pytest.approx(tp.controls.throttle_norm, abs=1e-4)
    for mine, theirs in ((Al, lm.A_long), (Bl, lm.B_long), (At, lm.A_lat), (Bt, lm.B_lat)):
        np.testing.assert_allclose(mine, theirs, atol=5e-4 * np.max(np.abs(theirs)))


def test_rpm_state_model_reduces_to_jsbsims_quasi_steady_linearisation(trimmed):
    """The longitudinal model with the propeller's rpm as a state, with the rpm eliminated at its
    equilibrium (n-dot = 0), is JSBSim's own linearisation (same 5e-4 as above): the rpm row and
    column are the propeller tables' and FGPropeller's power balance, nothing else."""
    idm, _, _, lm = trimmed
    p, af = fit.read_xml_params(), fit.Airframe()
    t = fit.linear_model(p, af, idm.airspeed_mps)[4]
    A5, _ = fit.longitudinal_model_with_rpm(p, af, idm.airspeed_mps, t)
    qs = A5[:4, :4] - np.outer(A5[:4, 4], A5[4, :4]) / A5[4, 4]
    np.testing.assert_allclose(qs, lm.A_long, atol=5e-4 * np.max(np.abs(lm.A_long)))
    assert 0.5 < -1.0 / A5[4, 4] < 1.0  # s: the rpm lag with ixx 4e-4 kg m^2 (performance table ~0.8 s)


def test_all_five_modes_within_targets(trimmed):
    """Frequencies / inverse time constants within 10 %, damping ratios within 0.05, but the
    short-period damping, judged short in fidelity.MODE_SHORT (0.83 against 0.76, not exempt):
    within 0.07. The short period and phugoid with the propeller's rpm as a state, as JSBSim
    flies them and skyscout fidelity judges them."""
    idm, _, _, lm = trimmed
    p, af = fit.read_xml_params(), fit.Airframe()
    A5, _ = fit.longitudinal_model_with_rpm(p, af, idm.airspeed_mps, fit.linear_model(p, af, idm.airspeed_mps)[4])
    m = fit.modes(A5, lm.A_lat)
    mi = fit.modes(idm.A_long, idm.A_lat)
    for v, vi in ((m.sp_wn, mi.sp_wn), (m.ph_wn, mi.ph_wn), (m.roll_inv_tau, mi.roll_inv_tau),
                  (m.dr_wn, mi.dr_wn), (m.spiral_inv_tau, mi.spiral_inv_tau)):
        assert v == pytest.approx(vi, rel=0.10)
    for v, vi in ((m.ph_zeta, mi.ph_zeta), (m.dr_zeta, mi.dr_zeta)):
        assert v == pytest.approx(vi, abs=0.05)
    assert ("short_period", "zeta") in fidelity.MODE_SHORT and not fidelity.MODE_NOTES
    assert m.sp_zeta == pytest.approx(mi.sp_zeta, abs=0.07)
    assert m.sp_wn > 7.0  # rad/s: the prototype reached 6.2 of 8.1


def test_moment_derivatives(trimmed):
    """Nine of the eleven named derivatives within 10 %. M_q and L_r are physically unmatchable
    (fidelity.UNMATCHABLE says why) but keep their physical sign."""
    idm, _, _, lm = trimmed
    t = to_thesis_inputs(lm, idm.throttle_gf_per_norm, idm.sign)
    for name in fit.DERIVS:
        v = fit.derivative_value(name, t.A_long, t.B_long, t.A_lat, t.B_lat)
        vi = fit.derivative_value(name, idm.A_long, idm.B_long, idm.A_lat, idm.B_lat)
        if name in ("M_q", "L_r"):
            blk, i, j, mat = fit.DERIVS[name]
            assert (blk, mat, i, j) in fidelity.UNMATCHABLE
            assert math.copysign(1.0, v) == math.copysign(1.0, vi)
        else:
            assert v == pytest.approx(vi, rel=0.10), name


def test_every_coefficient_inside_its_bound_and_inertias_consistent():
    p = fit.read_xml_params()
    for n, (lo, hi, _) in fit.BOUNDS.items():
        tol = 1e-5 * (hi - lo)  # the XML stores 8 significant digits
        assert lo - tol <= p[n] <= hi + tol, n
    ixx, iyy = p["Ixx"], p["Iyy"]
    izz = p["Izz_frac"] * (ixx + iyy)
    assert izz <= ixx + iyy and ixx <= iyy + izz and iyy <= ixx + izz  # triangle inequalities
    tilt_rad = 0.5 * math.atan2(2 * abs(p["Ixz"]), izz - ixx)
    assert tilt_rad < math.radians(12.0)  # principal x axis near the body x axis


def test_xml_write_read_roundtrip(tmp_path):
    """write_xml_params then read_xml_params gives the values back, and JSBSim loads the result."""
    shutil.copytree(resources.aircraft_dir().parent, tmp_path / "aircraft")
    xml = tmp_path / "aircraft" / "skyscout" / "skyscout.xml"
    p = fit.read_xml_params(xml)
    q = {k: v * (1.01 if k != "CYr" else 1.0) + (0.001 if k == "CYr" else 0.0) for k, v in p.items()}
    fit.write_xml_params(q, xml)
    back = fit.read_xml_params(xml)
    for k in q:
        assert back[k] == pytest.approx(q[k], rel=1e-7, abs=1e-12), k
    plant = JsbsimPlant(aircraft_root=tmp_path)
    plant.reset(InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=13.0))
    assert plant.fdm[PROPS["aero_coeff_prefix"] + "Cmq"] == pytest.approx(q["Cmq"], rel=1e-7)


@pytest.mark.parametrize("name", ["elevator", "aileron", "rudder"])
def test_3211_doublets_nrmse_within_15_percent(name):
    """Thesis Table 4.1 3-2-1-1 inputs through the nonlinear JSBSim plant against the identified
    model: NRMSE <= 15 % for the judged channels over 10 s (elevator -> theta 9.9 % since the fit
    takes its modes and doublets with the propeller's rpm as a state; 16.6 % before, issue 14)."""
    idm = fit.load_identified()
    d = next(x for x in fit.DOUBLETS if x.name == name)
    resp = fidelity._fly_doublet(d, idm)
    A, B = (idm.A_long, idm.B_long) if d.block == "long" else (idm.A_lat, idm.B_lat)
    _, xref = fit.linear_response(A, B, d)
    for o in d.outputs:
        assert fit.nrmse(resp[o], xref[:, fit._OUT_INDEX[d.block][o]]) <= 0.15, o


def test_stall_limits_the_trimmable_speed():
    """Physically plausible beyond the trim point: 10 m/s trims below the stall angle (a trimmed
    CLmax ~1.13 gives a 1 g stall near 7.7 m/s), 7 m/s does not."""
    p = JsbsimPlant()
    p.reset(InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=10.0))
    assert p.fdm[PROPS["alpha_rad"]] < fit.Airframe().alpha_stall_rad
    with pytest.raises(TrimError):
        p.reset(InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=7.0))


def test_surface_commands_saturate_at_the_deflection_limit():
    p = JsbsimPlant()
    p.reset(InitialCondition(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=13.0))
    c = p.trim_cmd()
    from skyscout.gnc.state import SurfaceCmd

    p.step(SurfaceCmd(1.0, -1.0, 1.0, c.throttle_norm),
           __import__("skyscout.sim.core.plant", fromlist=["CALM"]).CALM, 0.2)
    lim = p.fdm[PROPS["max_deflection_rad"]]
    assert p.fdm[PROPS["aileron_pos_rad"]] == pytest.approx(lim)
    assert p.fdm[PROPS["elevator_pos_rad"]] == pytest.approx(-lim)
    assert p.fdm[PROPS["rudder_pos_rad"]] == pytest.approx(lim)


def test_xml_holds_the_fit_optimum():
    """Regression: the XML must hold the result of `python -m skyscout.sim.model_id.refit --write`, not hand edits.
    Three more least-squares steps from the XML values lower the fit cost by < 1 %."""
    from scipy.optimize import least_squares

    prob = fit.Problem(fit.load_identified(), fit.Airframe())
    p = fit.read_xml_params()
    lo = np.array([fit.BOUNDS[n][0] for n in fit.NAMES])
    hi = np.array([fit.BOUNDS[n][1] for n in fit.NAMES])
    x0 = np.clip(np.array([p[n] for n in fit.NAMES]), lo + 1e-9, hi - 1e-9)
    c0 = 0.5 * float(np.sum(prob.residuals(x0) ** 2))
    res = least_squares(prob.residuals, x0, bounds=(lo, hi), x_scale=hi - lo, max_nfev=3, diff_step=1e-6)
    assert res.cost >= 0.99 * c0


def test_identified_yaml_carries_the_current_jsbsim_trim():
    """Regression: identified.yaml jsbsim_trim (read by plants that report absolute levels) must
    be refreshed with the XML; `python -m skyscout.sim.model_id.refit --write` does both."""
    import yaml

    d = yaml.safe_load((resources.identified_model_path()).read_text())
    now = refit.jsbsim_trim_at_identified_point()
    for k, v in now.items():
        assert d["jsbsim_trim"][k] == pytest.approx(v, abs=1e-5), k  # 1e-5: the file keeps 6 decimals


def test_identified_yaml_carries_the_current_physical_sideslip_row(trimmed):
    """Regression: the beta_dot row the linear surrogate flies by default (identified.yaml
    physical_sideslip_row, loaded by sim.plants.linear.plant without running JSBSim) must be the fitted
    JSBSim Skyscout's linearisation at the identified trim; `python -m skyscout.sim.model_id.refit --write` refreshes it
    with the XML. Tolerance 1e-6 [1/s, or 1/s per rad]: the file keeps 8 significant digits of O(1)
    entries (< 1e-8) and stores the finite-difference rounding of absent terms (< 1e-9) as 0."""
    import yaml

    from skyscout.sim.plants.linear.plant import LinearPlant, sideslip_equation

    idm, _, tp, lm = trimmed
    lt = to_thesis_inputs(lm, idm.throttle_gf_per_norm, idm.sign)
    d = yaml.safe_load((resources.identified_model_path()).read_text())
    a, b = sideslip_equation(d, "physical")
    np.testing.assert_allclose(a, lt.A_lat[0], rtol=0, atol=1e-6)
    np.testing.assert_allclose(b, lt.B_lat[0], rtol=0, atol=1e-6)
    # taken at the identified trim, as the section says
    tr = d["physical_sideslip_row"]["trim"]
    assert tr["airspeed_mps"] == pytest.approx(idm.airspeed_mps, abs=1e-6) and tr["alt_m"] == idm.alt_m
    assert tr["alpha_rad"] == pytest.approx(tp.state.alpha_rad, abs=1e-6)
    # and the plant flies exactly these numbers (project signs in its B)
    plant = LinearPlant()
    np.testing.assert_array_equal(plant.a_lat[0], a)
    np.testing.assert_array_equal(plant.b_lat[0, :2], b * [idm.sign["aileron"], idm.sign["rudder"]])


def test_writing_the_physical_sideslip_row_changes_nothing_else(tmp_path):
    """`python -m skyscout.sim.model_id.refit --write` writes physical_sideslip_row and jsbsim_trim into
    identified.yaml: each writer adds or refreshes its own section and leaves every other line as it was."""
    import yaml

    src = resources.identified_model_path()
    text = src.read_text()
    path = tmp_path / "identified.yaml"
    # GIVEN the file without the section WHEN it is written THEN it is appended, all else equal
    i = text.index(refit._SIDESLIP_BEGIN)
    j = text.index("physical_sideslip_row:\n", i)
    k = j + text[j:].index("\n  B:")
    k = k + 1 + text[k + 1 :].index("\n") + 1
    without = text[:i] + text[k:]
    path.write_text(without)
    row = refit.write_physical_sideslip_row(path)
    got = path.read_text()
    assert got.startswith(without.rstrip("\n") + "\n")
    doc = yaml.safe_load(got)
    assert doc["physical_sideslip_row"]["A"] == row["A"] and doc["physical_sideslip_row"]["B"] == row["B"]
    # WHEN written again, and the trim block after it THEN nothing changes (both are idempotent
    # and the trim writer keeps the section)
    refit.write_physical_sideslip_row(path)
    refit.write_identified_trim(path)
    assert yaml.safe_load(path.read_text()) == doc


def test_refit_rewrites_are_atomic_and_keep_the_files_mode(tmp_path, monkeypatch):
    """refit --write rewrites identified.yaml and skyscout.xml through a temporary file: a failure
    half way (a kill, a full disk) leaves each file as it was and no temporary file; a rewritten
    file keeps its own mode, as open() would."""
    import os
    import stat

    from skyscout.sim.core import files

    shutil.copytree(resources.aircraft_dir().parent, tmp_path / "aircraft")
    xml = tmp_path / "aircraft" / "skyscout" / "skyscout.xml"
    ident = tmp_path / "identified.yaml"
    ident.write_text(resources.identified_model_path().read_text())
    os.chmod(ident, 0o640)
    os.chmod(xml, 0o664)
    before = {p: p.read_bytes() for p in (xml, ident)}

    def full(fd):
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as m:
        m.setattr(files.os, "fsync", full)
        with pytest.raises(OSError):
            refit.write_physical_sideslip_row(ident)
        with pytest.raises(OSError):
            refit.write_identified_trim(ident)
        with pytest.raises(OSError):
            fit.write_xml_params(fit.read_xml_params(xml), xml)
    assert {p: p.read_bytes() for p in (xml, ident)} == before
    assert not [p for p in (tmp_path, xml.parent) for q in p.iterdir() if files._TEMP_RE.match(q.name)]
    refit.write_identified_trim(ident)
    fit.write_xml_params(fit.read_xml_params(xml), xml)
    assert stat.S_IMODE(ident.stat().st_mode) == 0o640 and stat.S_IMODE(xml.stat().st_mode) == 0o664
