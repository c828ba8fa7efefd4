# Identified linear model of the Hitec Skyscout (thesis section 4.1, eqs 4.5-4.8), as data.
# Source of truth for the linear surrogate plant and the target of the JSBSim fit.
#
# The thesis labels the longitudinal state [V, alpha, q, theta] (eq 4.1), but row 3 of A_long is
# [0 0 0 1] (d x3/dt = x4): the matrices are in the order [V, alpha, theta, q]. Read them so.
# Inputs are in the thesis's own signs: throttle is thrust in grams-force (Table 4.1: "300 gf"
# doublet; X_dt = 0.0080 m/s^2 per gf implies a mass of ~1.23 kg), surfaces in radians.
# L_da < 0: a positive thesis aileron rolls LEFT; the project's aileron_rad > 0 rolls right, so
# da_thesis = -aileron_rad (see input_sign_to_project). Elevator and rudder signs agree.
source: "Lee 2015, Development of A* Real-time Path Planning Algorithm of UAV, eqs 4.5-4.8"
trim:
  airspeed_mps: 13.0       # cruise speed of the flight tests (thesis 4.2.1, 'Cruise Vel')
  alt_m: 100.0             # test altitude
  mass_kg: 1.23            # implied by X_dt = 0.0080 with throttle in gf
throttle_gf_per_norm: 800.0  # project choice: full throttle = 800 gf static thrust (shared with aircraft/skyscout propulsion)
longitudinal:
  state_names: [V, alpha, theta, q]
  state_units: [m/s, rad, rad, rad/s]
  input_names: [throttle, elevator]
  input_units: [gf, rad]
  A:
    - [0.0,      25.0414, -9.7545,  0.0]
    - [-0.4130, -12.0086,  0.9435,  2.2203]
    - [0.0,       0.0,     0.0,     1.0]
    - [-0.1204, -23.5155,  0.0,    -0.6636]
  B:
    - [0.0080,  10.0711]
    - [0.0003,   3.2113]
    - [0.0,      0.0]
    - [-0.0039, -15.3344]
lateral:
  state_names: [beta, phi, p, r]
  state_units: [rad, rad, rad/s, rad/s]
  input_names: [aileron, rudder]
  input_units: [rad, rad]
  A:
    - [0.0,      0.7231,  -0.1718,  -1.6319]
    - [0.0,      0.0,      0.9957,  -0.0942]
    - [-53.0053, 0.0,    -10.5207,  10.4250]
    - [7.3627,   0.0,     -3.3925,  -4.8898]
  B:
    - [-1.4129,  -1.7054]
    - [0.0,       0.0]
    - [-51.1925,  8.2723]
    - [-9.0546, -13.6097]
input_sign_to_project:      # thesis input = sign * project command (project units)
  throttle: 1.0             # gf per gf (the plant converts throttle_norm with throttle_gf_per_norm)
  elevator: 1.0
  aileron: -1.0
  rudder: 1.0
modes:                      # eigenvalues of the matrices above (checked by tests/unit/sim/model_id/test_identified.py)
  short_period: {wn_radps: 8.11, zeta: 0.76}
  phugoid: {wn_radps: 1.13, zeta: 0.13}
  roll_subsidence: {inv_tau_1ps: 10.63}
  dutch_roll: {wn_radps: 6.10, zeta: 0.36}
  spiral: {inv_tau_1ps: 0.38}
# jsbsim_trim: written by `python -m skyscout.sim.model_id.refit --write` (the fitted JSBSim Skyscout's
# trim at the trim point above, for plants that report absolute attitude and command levels)
jsbsim_trim:
  alpha_rad: 0.056073
  pitch_rad: 0.056073
  throttle_norm: 0.261405
  elevator_rad: 0.003707
  stall_airspeed_mps: 7.6616
# physical_sideslip_row: written by `python -m skyscout.sim.model_id.refit --write` from the fitted JSBSim
# Skyscout (sim.model_id.fidelity.jsbsim_linearised_model(): skyscout.xml trimmed wings level at the trim point
# above and linearised by finite differences, sim.plants.jsbsim.linearize). The beta_dot (side-force) row over the
# lateral states [beta, phi, p, r] (A) and the thesis's inputs [aileron (thesis sign), rudder] (B),
# which sim.plants.linear.plant.LinearPlant flies by default (sideslip_row='physical') instead of row 0 of
# lateral A and B above: that row is one no rigid aircraft has (sim.model_id.fidelity.UNMATCHABLE). The other
# rows (moments, phi) and the longitudinal model stay as identified.
physical_sideslip_row:
  source: "JSBSim Skyscout linearised at the identified trim (sim.model_id.fidelity.jsbsim_linearised_model)"
  trim: {airspeed_mps: 13.0, alt_m: 100.0, alpha_rad: 0.056073, pitch_rad: 0.056073}
  A: [-0.8846878, 0.75258201, 0.081197404, -0.99842831]  # d(beta)/dt per beta, phi [1/s]; per p, r [-]
  B: [0.0, 0.096175649]  # d(beta)/dt per aileron, rudder [1/s per rad]
