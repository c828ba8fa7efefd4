"""The identified model as data (aircraft/skyscout/identified.yaml): its stated modes, state
order and units agree with its own matrices (thesis eqs 4.5-4.8)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyscout.sim.model_id.fit import load_identified, modes


@pytest.fixture(scope="module")
def idm():
    return load_identified()


def test_stated_modes_are_the_eigenvalues_of_the_matrices(idm):
    """GIVEN identified.yaml WHEN its A matrices are decomposed THEN every mode it states matches
    (0.006: the file rounds to two decimals)."""
    import yaml

    from skyscout.sim.core import resources

    stated = yaml.safe_load((resources.identified_model_path()).read_text())["modes"]
    m = modes(idm.A_long, idm.A_lat)
    assert m.sp_wn == pytest.approx(stated["short_period"]["wn_radps"], abs=0.006)
    assert m.sp_zeta == pytest.approx(stated["short_period"]["zeta"], abs=0.006)
    assert m.ph_wn == pytest.approx(stated["phugoid"]["wn_radps"], abs=0.006)
    assert m.ph_zeta == pytest.approx(stated["phugoid"]["zeta"], abs=0.006)
    assert m.roll_inv_tau == pytest.approx(stated["roll_subsidence"]["inv_tau_1ps"], abs=0.006)
    assert m.dr_wn == pytest.approx(stated["dutch_roll"]["wn_radps"], abs=0.006)
    assert m.dr_zeta == pytest.approx(stated["dutch_roll"]["zeta"], abs=0.006)
    assert m.spiral_inv_tau == pytest.approx(stated["spiral"]["inv_tau_1ps"], abs=0.006)


def test_longitudinal_state_order_is_v_alpha_theta_q(idm):
    """Row 3 of A_long is d(theta)/dt = q: the matrices are in [V, alpha, theta, q] order, not the
    [V, alpha, q, theta] eq 4.1 labels."""
    np.testing.assert_array_equal(idm.A_long[2], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(idm.B_long[2], [0.0, 0.0])
    # theta enters V-dot as -g cos(gamma0): about -9.75 m/s^2 per rad
    assert idm.A_long[0, 2] == pytest.approx(-9.80, rel=0.01)


def test_throttle_in_gf_implies_the_stated_mass(idm):
    """X_dt = 0.0080 m/s^2 per unit throttle is g/m per gram-force: m = 9.807e-3 / X_dt = 1.23 kg."""
    import yaml

    from skyscout.sim.core import resources

    d = yaml.safe_load((resources.identified_model_path()).read_text())
    mass = 9.80665e-3 / idm.B_long[0, 0]
    assert mass == pytest.approx(d["trim"]["mass_kg"], rel=0.01)  # 1 %: X_dt has 2 significant digits


def test_lateral_kinematic_row_and_signs(idm):
    """phi-dot = p + tan(theta0) r: the p entry is ~1; L_da < 0 means a positive thesis aileron
    rolls left, which the project's sign table flips."""
    assert idm.A_lat[1, 2] == pytest.approx(1.0, abs=0.01)
    assert idm.A_lat[1, 0] == 0.0 and idm.A_lat[1, 1] == 0.0
    assert idm.B_lat[2, 0] < 0.0
    assert idm.sign["aileron"] == -1.0
    assert all(abs(v) == 1.0 for v in idm.sign.values())


def test_identified_model_is_stable_with_the_stated_mode_shapes(idm):
    """All eigenvalues in the left half plane; two complex pairs longitudinally, one pair and two
    real roots laterally (roll and spiral)."""
    el = np.linalg.eigvals(idm.A_long)
    et = np.linalg.eigvals(idm.A_lat)
    assert np.all(el.real < 0) and np.all(et.real < 0)
    assert np.sum(np.abs(el.imag) > 1e-6) == 4
    assert np.sum(np.abs(et.imag) > 1e-6) == 2
    assert math.isfinite(float(np.linalg.cond(idm.A_lat)))
