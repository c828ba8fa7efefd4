"""The Skyscout airframe in plain JSBSim (the aircraft folder alone, JSBSim's own calls): FGTrim
trims it from 9 to 20 m/s, and it stays inside the physical bounds of issue 14 (drag polar, lift
slope, elevator authority, best L/D, propeller static thrust)."""

from __future__ import annotations

import math
import shutil

import pytest

jsbsim = pytest.importorskip("jsbsim")

from skyscout.sim.core import resources  # noqa: E402

pytestmark = pytest.mark.jsbsim

FT = 0.3048  # m per ft
LBF_N = 4.4482216152605
AR = 1.70**2 / 0.300  # aspect ratio of skyscout.xml's wing
LIFTING_LINE_CLA = 2 * math.pi * AR / (2 + math.sqrt(AR**2 + 4))  # Helmbold, 5.11 /rad
SPEEDS_MPS = (9.0, 11.0, 13.0, 16.0, 20.0)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """A JSBSim root holding nothing but a copy of aircraft/skyscout (plain-JSBSim layout)."""
    r = tmp_path_factory.mktemp("jsbsim_root")
    shutil.copytree(resources.aircraft_dir(), r / "aircraft" / resources.AIRCRAFT)
    return r


def _fdm(root):
    jsbsim.FGJSBBase().debug_lvl = 0
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_debug_level(0)
    fdm.disable_output()
    assert fdm.load_model("skyscout")
    fdm.set_dt(1 / 200)
    fdm["ic/h-sl-ft"] = 100.0 / FT
    fdm["ic/lat-geod-deg"] = 37.2
    return fdm


def _plain_trim(root, v_mps):
    """The plain-JSBSim recipe: IC, start the engine, a throttle guess, one step, do_simple_trim=1."""
    fdm = _fdm(root)
    fdm["ic/vt-fps"] = v_mps / FT
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["fcs/throttle-cmd-norm"] = 0.3
    fdm.run()
    fdm["simulation/do_simple_trim"] = 1  # raises jsbsim.TrimFailureError when FGTrim fails
    return fdm


@pytest.fixture(scope="module")
def trims(root):
    out = {}
    for v in SPEEDS_MPS:
        fdm = _plain_trim(root, v)
        out[v] = {"alpha_deg": fdm["aero/alpha-deg"], "elevator_deg": math.degrees(fdm["fcs/elevator-pos-rad"]),
                  "throttle": fdm["fcs/throttle-cmd-norm"], "lod": fdm["forces/lod-norm"],
                  "gamma_deg": fdm["flight-path/gamma-deg"], "vt_mps": fdm["velocities/vt-fps"] * FT}
    return out


def test_do_simple_trim_succeeds_from_9_to_20_mps(trims):
    """GIVEN plain JSBSim and the aircraft folder alone WHEN do_simple_trim=1 runs at 9, 11, 13,
    16, 20 m/s THEN it succeeds, level, at that speed, with the throttle inside (0, 1)."""
    for v, t in trims.items():
        assert t["vt_mps"] == pytest.approx(v, abs=0.05)
        assert abs(t["gamma_deg"]) < 0.1
        assert 0.0 < t["throttle"] < 1.0, (v, t)


def test_elevator_authority_leaves_3_deg_from_9_to_20_mps(trims):
    """9 m/s is at or above 1.15 x the 1 g stall speed (test_stall_speed_...): every trim keeps >= 3 deg
    of the +/-25 deg elevator in hand, and the trim elevator moves nose-up as the speed falls."""
    de = [trims[v]["elevator_deg"] for v in SPEEDS_MPS]
    assert all(abs(d) <= 22.0 for d in de), de
    assert de == sorted(de), de  # more up-elevator (negative) at lower speed


def test_lift_to_drag_is_a_trainers(trims):
    """Best trimmed L/D 7-12 (a 1.7 m foam trainer), and L/D falls off on both sides of it."""
    lod = [trims[v]["lod"] for v in SPEEDS_MPS]
    assert 7.0 <= max(lod) <= 12.0, lod
    assert lod[-1] < max(lod) and trims[13.0]["lod"] > 5.0, lod


def test_drag_polar_and_lift_slope_inside_physical_bounds(root):
    """CD0 0.03-0.05, Oswald e 0.7-0.9 at AR 9.6, CL_alpha within 10 % of lifting-line theory."""
    fdm = _fdm(root)
    cd0, k, cla = fdm["skyscout/aero/CD0"], fdm["skyscout/aero/K"], fdm["skyscout/aero/CLa"]
    e = 1.0 / (math.pi * AR * k)
    assert 0.03 <= cd0 <= 0.05
    assert 0.7 - 1e-6 <= e <= 0.9 + 1e-6
    assert abs(cla / LIFTING_LINE_CLA - 1.0) <= 0.10 + 1e-6


def test_stall_speed_leaves_9_mps_at_115_percent_and_the_stall_breaks(root):
    """The 1 g stall (largest trimmed-in-pitch lift coefficient) is at most 9 / 1.15 m/s, and past
    the stall angle the lift coefficient drops (the break is kept)."""
    fdm = _fdm(root)
    fdm["ic/vt-fps"] = 13.0 / FT
    a_st = fdm["skyscout/aero/alpha_stall_rad"]
    cl = []
    for a_deg in [x * 0.25 for x in range(0, 80)]:
        a = math.radians(a_deg)
        fdm["ic/alpha-rad"] = a
        fdm["ic/theta-rad"] = a
        de = -(fdm["skyscout/aero/Cm0"] + fdm["skyscout/aero/Cma"] * a) / fdm["skyscout/aero/Cmde"]
        fdm["fcs/elevator-cmd-norm"] = de / fdm["skyscout/fcs/max-deflection-rad"]
        fdm.run_ic()
        cl.append(fdm["forces/fwz-aero-lbs"] * LBF_N / (fdm["aero/qbar-psf"] * LBF_N / FT**2 * 0.300))
    clmax = max(cl)
    w_n = 1.23 * 9.7989
    v_stall = math.sqrt(2 * w_n / (1.21329 * 0.300 * clmax))
    assert 1.15 * v_stall <= 9.0, v_stall
    i_past = next(i for i, a in enumerate(x * 0.25 for x in range(0, 80)) if math.radians(a) > a_st + math.radians(1))
    assert cl[i_past] < 0.5 * clmax


def test_propeller_static_thrust_is_identified_full_throttle_and_falls_with_airspeed(root):
    """Full throttle: 800 gf static (identified.yaml throttle_gf_per_norm) within 1 %, and less at
    13 and 20 m/s (the UIUC tables' C_T falls with the advance ratio)."""
    import yaml

    gf = yaml.safe_load(resources.identified_model_path().read_text())["throttle_gf_per_norm"]
    thrust_n = []
    for v in (0.0, 13.0, 20.0):
        fdm = _fdm(root)
        fdm["ic/vt-fps"] = v / FT
        fdm.run_ic()
        fdm["fcs/throttle-cmd-norm"] = 1.0
        fdm.run()
        for _ in range(5):
            fdm.get_propulsion().get_steady_state()
        thrust_n.append(fdm["propulsion/engine/thrust-lbs"] * LBF_N)
    assert thrust_n[0] == pytest.approx(gf * 9.80665e-3, rel=0.01)
    assert thrust_n[0] > thrust_n[1] > thrust_n[2] > 0.0
