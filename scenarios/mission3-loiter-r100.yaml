# Thesis 4.2.3, mission 3 (Figs 4.8-4.9): loiter about the origin with the uplinked radius.
name: mission3-loiter-r100
description: "Mission 3: loiter circle of radius 100 m about the origin, clockwise."
origin: {lat_deg: 37.20, lon_deg: 126.83, alt_m: 0.0}
map:
  extent_ne_m: [[-2000, -2000], [2000, 2000]]
start: {pos_ne_m: [0, -100], alt_m: 100, heading_deg: 0, airspeed_mps: 13}
mission:
  number: 3
  loiter_radius_m: 100        # |R| >= 10, + = clockwise (right turns)
duration_s: 120
expect:
  status: ok
  radius_err_rms_m: {max: 2.0}                         # target: radius error RMS <= 2 m
  alt_err_m: {min: -3.0, max: 3.0}
