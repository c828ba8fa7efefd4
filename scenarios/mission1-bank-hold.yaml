# Thesis 4.2.3, mission 1 (Figs 4.4-4.5): hold the uplinked bank angle; checks the autopilot.
name: mission1-bank-hold
description: "Mission 1: bank hold at target phi 20 deg from wings-level cruise."
origin: {lat_deg: 37.20, lon_deg: 126.83, alt_m: 0.0}
map:
  extent_ne_m: [[-2000, -2000], [2000, 2000]]
start: {pos_ne_m: [0, 0], alt_m: 100, heading_deg: 0, airspeed_mps: 13}
mission:
  number: 1
  target_phi_deg: 20          # -60..60, + = right
duration_s: 30
expect:
  status: ok
  roll_err_deg: {min: -1.0, max: 1.0, after_s: 5}     # target: bank error <= 1 deg 5 s after the command
  roll_deg: {min: 19.0, max: 21.0, after_s: 5}        # and the bank is the uplinked 20 deg, not just the FCC's command
  alt_err_m: {min: -3.0, max: 3.0}
