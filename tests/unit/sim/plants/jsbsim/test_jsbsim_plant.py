"""JSBSim Skyscout plant: plain-JSBSim trim, project trim, determinism, fault detection, air."""

from __future__ import annotations

import math

import numpy as np
import pytest

jsbsim = pytest.importorskip("jsbsim")

from skyscout.gnc.state import SurfaceCmd  # noqa: E402
from skyscout.sim.core.plant import CALM, STATUS_CRASH_GROUND, STATUS_NONFINITE, AirSample, InitialCondition, step_fault  # noqa: E402
from skyscout.sim.plants.jsbsim.plant import PROPS, JsbsimPlant, open_fdm  # noqa: E402
from skyscout.sim.plants.jsbsim.trim import jsbsim_trim  # noqa: E402

pytestmark = pytest.mark.jsbsim

DT = 0.02  # s: the 50 Hz guidance period


def _ic(**kw) -> InitialCondition:
    base = dict(pos_ne_m=(0.0, 0.0), alt_m=100.0, heading_rad=0.0, airspeed_mps=13.0)
    base.update(kw)
    return InitialCondition(**base)


@pytest.mark.parametrize("airspeed_mps", [10.0, 13.0, 16.0])
def test_plain_jsbsim_trim_succeeds_with_small_residuals(airspeed_mps):
    """GIVEN the aircraft in plain JSBSim WHEN do_simple_trim=1 runs after set-running=-1
    THEN it succeeds (no TrimFailureError) and leaves tiny accelerations."""
    fdm = open_fdm(1 / 200)
    fdm[PROPS["ic_h_sl_ft"]] = 100.0 / 0.3048
    fdm[PROPS["ic_lat_geod_deg"]] = 37.2
    acc = jsbsim_trim(fdm, airspeed_mps, mode=1)
    # 1e-3 m/s^2 and 1e-3 rad/s^2: FGTrim's own default tolerances are of this order
    assert np.all(np.abs(acc[:3]) < 1e-3), acc
    assert np.all(np.abs(acc[3:]) < 1e-3), acc
    assert 0.0 < fdm[PROPS["throttle_cmd_norm"]] < 1.0


@pytest.mark.parametrize("airspeed_mps,roll_rad", [(10.0, 0.0), (13.0, 0.0), (16.0, 0.0), (13.0, 0.5)])
def test_reset_trims_and_state_holds(airspeed_mps, roll_rad):
    """GIVEN a trimmed reset WHEN the trim commands are held for 2 s in calm air
    THEN airspeed, altitude and bank stay put (straight or turning)."""
    p = JsbsimPlant()
    s0 = p.reset(_ic(airspeed_mps=airspeed_mps, roll_rad=roll_rad, heading_rad=1.0))
    assert s0.airspeed_mps == pytest.approx(airspeed_mps, abs=1e-6)  # m/s: trim solves it exactly
    assert s0.alt_m == pytest.approx(100.0, abs=1e-6)
    assert s0.heading_rad == pytest.approx(1.0, abs=1e-9)
    s = s0
    for _ in range(100):
        s = p.step(p.trim_cmd(), CALM, DT)
    assert s.t_s == pytest.approx(2.0, abs=1e-9)
    # 0.05 m/s, 0.1 m, 0.01 rad over 2 s: a trim residual of 1e-7 integrates to far less
    assert s.airspeed_mps == pytest.approx(airspeed_mps, abs=0.05)
    assert s.alt_m == pytest.approx(100.0, abs=0.1)
    assert s.roll_rad == pytest.approx(roll_rad, abs=0.01)
    # specific force in level flight: ~ -g/cos(roll) along body z
    assert s.accel_frd_mps2[2] == pytest.approx(-9.80 / math.cos(roll_rad), rel=0.02)


def test_position_heading_and_terrain_follow_the_ic():
    """GIVEN an IC off the origin above raised terrain THEN the state starts there, and flying
    straight north-east moves it along the heading."""
    p = JsbsimPlant()
    ic = _ic(pos_ne_m=(300.0, -200.0), heading_rad=math.pi / 4, origin_alt_m=50.0, terrain_alt_m=20.0)
    s0 = p.reset(ic)
    np.testing.assert_allclose(s0.pos_ned_m, [300.0, -200.0, -100.0], atol=1e-6)  # m: same map both ways
    assert p.fdm[PROPS["terrain_asl_ft"]] * 0.3048 == pytest.approx(70.0, abs=1e-3)
    for _ in range(250):
        s = p.step(p.trim_cmd(), CALM, DT)
    d = s.pos_ned_m[:2] - s0.pos_ned_m[:2]
    assert math.atan2(d[1], d[0]) == pytest.approx(math.pi / 4, abs=0.01)  # rad: trimmed, no wind
    assert np.hypot(*d) == pytest.approx(13.0 * 5.0, rel=0.01)


def test_same_inputs_give_bit_identical_runs():
    """GIVEN two plants with the same IC, command sequence and builtin-turbulence seed
    THEN the trajectories are bit-identical."""
    from skyscout.sim.plants.jsbsim.plant import BuiltinTurbulence

    def run():
        p = JsbsimPlant(builtin_turbulence=BuiltinTurbulence(w20_mps=5.0, severity=3, seed=11))
        p.reset(_ic())
        c0 = p.trim_cmd()
        out = []
        for k in range(100):
            cmd = SurfaceCmd(c0.aileron_rad + 0.05 * math.sin(0.3 * k), c0.elevator_rad,
                             c0.rudder_rad, c0.throttle_norm)
            air = AirSample(np.array([1.0, -2.0, 0.1]), np.array([0.01, 0.0, -0.01]))
            s = p.step(cmd, air, DT)
            out.append(np.concatenate([s.pos_ned_m, s.euler_rad, s.omega_frd_radps]))
        return np.array(out)

    a, b = run(), run()
    assert np.array_equal(a, b)
    assert np.ptp(a[:, 3]) > 1e-3  # the run is not trivially constant


def test_one_air_sample_held_over_steps_flies_as_fresh_copies_do():
    """GIVEN an air sequence in which the same AirSample object is handed for several steps (the
    plant then skips rewriting it) WHEN flown THEN the trajectory is bit-identical to flying a
    fresh copy every step; and each state's cached floats are its array values."""
    samples = [AirSample(np.array([1.0, -2.0, 0.1]), np.array([0.01, 0.0, -0.01])),
               AirSample(np.array([0.0, 3.0, -0.2]), np.array([0.0, 0.02, 0.0]))]

    def run(copy: bool):
        p = JsbsimPlant()
        p.reset(_ic())
        out = []
        for k in range(60):
            air = samples[(k // 10) % 2]  # the same object for 10 steps, then the other one
            if copy:
                air = AirSample(air.vel_ned_mps.copy(), air.omega_frd_radps.copy())
            s = p.step(p.trim_cmd(), air, DT)
            assert s.floats == tuple(np.concatenate([s.pos_ned_m, s.vel_ned_mps, s.euler_rad,
                                                     s.omega_frd_radps]).tolist())
            out.append(np.concatenate([s.pos_ned_m, s.vel_ned_mps, s.euler_rad, s.omega_frd_radps]))
        return np.array(out), p.total_wind_ned_mps()

    (a, wa), (b, _) = run(False), run(True)
    assert np.array_equal(a, b)
    np.testing.assert_allclose(wa, samples[1].vel_ned_mps, atol=1e-9)  # the last sample is what JSBSim has


def test_builtin_turbulence_has_the_milspec_vertical_intensity():
    """GIVEN builtin Milspec turbulence with W20 = 6 m/s at 100 m THEN the RMS of JSBSim's
    vertical wind is the MIL-F-8785C sigma_w = 0.1 W20 (below 1000 ft it does not depend on the
    height, so the open-loop aircraft's drift does not move it); without turbulence the total
    wind is the steady wind we wrote.

    The vertical channel is the one a short test can pin down: its integral time is ~3.5 s
    (L_w / 2V, docs/wind-sensors.md) where u and v take 10-20 s. 4 seeds x 60 s is ~70
    integral times: the RMS of a zero-mean Gaussian process over them scatters by
    sqrt(tau / 2T) ~ 8 % (measured over 10 groups of 4 seeds: -14 % .. +15 %; these seeds -8 %),
    so +-30 % holds with margin, while W20 written in m/s instead of ft/s (x 0.305) or converted
    twice (x 3.28) is far outside it."""
    from skyscout.sim.environment.wind import dryden_low_altitude
    from skyscout.sim.plants.jsbsim.plant import BuiltinTurbulence

    w20_mps = 6.0
    down = []
    for seed in (3, 4, 5, 6):
        p = JsbsimPlant(builtin_turbulence=BuiltinTurbulence(w20_mps=w20_mps, severity=3, seed=seed))
        p.reset(_ic())
        for _ in range(3000):  # 60 s
            p.step(p.trim_cmd(), CALM, DT)
            down.append(p.total_wind_ned_mps()[2])
    sigma_w = dryden_low_altitude(100.0, w20_mps).sigma_w_mps
    assert sigma_w == pytest.approx(0.1 * w20_mps)
    rms = math.sqrt(np.mean(np.square(down)))  # about zero: no mean wind, so no mean to remove
    assert rms == pytest.approx(sigma_w, rel=0.30)
    q = JsbsimPlant()
    q.reset(_ic())
    q.step(q.trim_cmd(), AirSample(np.array([0.0, 10.0, 0.0])), DT)
    np.testing.assert_allclose(q.total_wind_ned_mps(), [0.0, 10.0, 0.0], atol=1e-9)


def test_wind_is_toward_direction():
    """GIVEN a 5 m/s wind blowing toward the east THEN at every step the ground velocity minus
    the wind is the air-relative velocity, whose magnitude is the true airspeed, and the track
    drifts east (the weathercock turn into the wind takes back most of the drift)."""
    p = JsbsimPlant()
    p.reset(_ic())
    wind = np.array([0.0, 5.0, 0.0])
    air = AirSample(wind)
    for _ in range(50):
        s = p.step(p.trim_cmd(), air, DT)
        # 1e-6 relative: the identity holds to float precision inside JSBSim
        assert np.linalg.norm(s.vel_ned_mps - wind) == pytest.approx(s.airspeed_mps, rel=1e-6)
    assert s.pos_ned_m[1] > 0.5  # m: carried east (a from-direction wind would push it west)


def test_air_rotation_acts_through_rate_derivatives():
    """GIVEN a positive air roll rate THEN the aircraft rolls the same way (Cl_p < 0 damps the
    body rate relative to the air, so it is dragged toward the air's rotation)."""
    p = JsbsimPlant()
    p.reset(_ic())
    air = AirSample(omega_frd_radps=np.array([0.3, 0.0, 0.0]))
    for _ in range(10):
        s = p.step(p.trim_cmd(), air, DT)
    assert s.omega_frd_radps[0] > 0.05  # rad/s


def test_nan_command_detected_within_one_step_and_never_integrated():
    """GIVEN a NaN elevator WHEN stepped THEN step_fault reports nonfinite on that very step, and
    the FDM itself stays finite (the NaN never reached JSBSim)."""
    p = JsbsimPlant()
    ic = _ic()
    p.reset(ic)
    c = p.trim_cmd()
    s = p.step(c, CALM, DT)
    assert step_fault(c, s, ic) is None
    bad = SurfaceCmd(c.aileron_rad, float("nan"), c.rudder_rad, c.throttle_norm)
    s = p.step(bad, CALM, DT)
    assert step_fault(bad, s, ic) == STATUS_NONFINITE
    assert math.isfinite(p.fdm[PROPS["theta_rad"]])
    s = p.step(c, AirSample(np.array([np.nan, 0.0, 0.0])), DT)
    assert step_fault(c, s, ic) == STATUS_NONFINITE


@pytest.mark.parametrize("terrain_alt_m", [0.0, 20.0])
def test_ground_impact_detected_within_one_step(terrain_alt_m):
    """GIVEN a dive from 3 m above the terrain WHEN stepped at 50 Hz THEN step_fault reports
    crash_ground on the first step whose start was above ground and whose straight-line descent
    reaches it, and the state is still finite."""
    p = JsbsimPlant()
    ic = _ic(alt_m=terrain_alt_m + 3.0, terrain_alt_m=terrain_alt_m)
    p.reset(ic)
    c = p.trim_cmd()
    dive = SurfaceCmd(c.aileron_rad, c.elevator_rad + 0.2, c.rudder_rad, c.throttle_norm)
    prev = None
    for k in range(300):
        s = p.step(dive, CALM, DT)
        status = step_fault(dive, s, ic)
        if status is not None:
            break
        prev = s
    assert status == STATUS_CRASH_GROUND
    assert s.is_finite()
    # the previous step was healthy and its sink rate carried it below ground within 1.5 steps
    assert prev is not None and prev.alt_m > terrain_alt_m
    assert prev.alt_m - terrain_alt_m < 1.5 * DT * prev.vel_ned_mps[2]


def test_step_rejects_dt_not_a_multiple_of_the_plant_step():
    p = JsbsimPlant(dt_s=1 / 200)
    p.reset(_ic())
    with pytest.raises(ValueError):
        p.step(p.trim_cmd(), CALM, 0.0123)


def test_plain_jsbsim_script_with_the_shipped_ic_file():
    """GIVEN only plain JSBSim calls: load the model and aircraft/skyscout/ic_cruise.xml, run the
    IC, trim THEN it trims level at 13 m/s over the test site with the project trim's throttle."""
    from skyscout.sim.plants.jsbsim.trim import TrimTarget, trim_fdm

    fdm = open_fdm(1 / 200)
    fdm.load_ic("ic_cruise", True)
    fdm.run_ic()
    assert fdm[PROPS["lat_geod_rad"]] == pytest.approx(math.radians(37.2), abs=1e-9)
    fdm[PROPS["throttle_cmd_norm"]] = 0.3
    fdm.run()
    fdm[PROPS["do_simple_trim"]] = 1
    assert fdm[PROPS["gamma_rad"]] == pytest.approx(0.0, abs=2e-4)  # rad: level
    thr = fdm[PROPS["throttle_cmd_norm"]]
    tp = trim_fdm(fdm, TrimTarget(13.0))
    assert thr == pytest.approx(tp.controls.throttle_norm, abs=2e-3)  # FGTrim's own tolerance


def test_ground_contacts_stay_stable_after_impact():
    """GIVEN a glide into the ground with the motor off WHEN stepping on for 8 s after impact
    THEN JSBSim stays finite and the airframe rests on its contacts (the 300 N/m springs keep
    omega*dt ~ 0.15 at dt = 1/200 s; full-size stiffness would explode)."""
    p = JsbsimPlant()
    p.reset(_ic(alt_m=3.0))
    c = p.trim_cmd()
    glide = SurfaceCmd(c.aileron_rad, c.elevator_rad + 0.1, c.rudder_rad, 0.0)
    alts = []
    for _ in range(500):
        s = p.step(glide, CALM, DT)
        assert s.is_finite()
        alts.append(s.alt_m)
    tail = np.array(alts[-100:])
    assert np.all(np.abs(tail) < 0.1)  # m: resting, CG within the contacts' compression
    assert np.ptp(tail) < 1e-3  # m: settled, no bouncing
    assert s.airspeed_mps < 1.0  # friction stopped it


@pytest.mark.jsbsim
@pytest.mark.parametrize("wind_ned_mps", [(-5.0, 0.0, 0.0), (3.0, -4.0, 0.0)])
def test_reset_in_a_steady_wind_starts_trimmed_in_it(wind_ned_mps):
    """Regression: JSBSim used to be trimmed in still air, so a mean wind arrived as a step at
    t = 0 (a 5 m/s tailwind cost 2.7 m/s of airspeed and 7 m of height)."""
    plant = JsbsimPlant()
    ic = InitialCondition((0.0, 0.0), 100.0, 0.0, 13.0, wind_ned_mps=wind_ned_mps)
    s0 = plant.reset(ic)
    air = AirSample(np.array(wind_ned_mps, dtype=float))
    cmd = plant.trim_cmd()
    s = s0
    for _ in range(250):  # 5 s open loop at the trim commands
        s = plant.step(cmd, air, 0.02)
    assert s0.airspeed_mps == pytest.approx(13.0, abs=1e-6)
    assert s.airspeed_mps == pytest.approx(13.0, abs=0.05)  # 5 cm/s: trim residual over 5 s
    assert s.alt_m == pytest.approx(100.0, abs=0.1)  # 10 cm
    # ground velocity = air-relative velocity (13 m/s north) + wind
    np.testing.assert_allclose(s.vel_ned_mps[:2], np.array([13.0, 0.0]) + np.array(wind_ned_mps[:2]), atol=0.05)
