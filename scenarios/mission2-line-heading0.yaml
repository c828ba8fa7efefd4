# Thesis 4.2.3, mission 2 (Figs 4.6-4.7): capture and follow the line north through the origin.
name: mission2-line-heading0
description: "Mission 2: line north through the origin, initial heading 0 deg, captured from the side."
origin: {lat_deg: 37.20, lon_deg: 126.83, alt_m: 0.0}
map:
  extent_ne_m: [[-2000, -2000], [2000, 2000]]
start: {pos_ne_m: [-300, -150], alt_m: 100, heading_deg: 0, airspeed_mps: 13}
mission:
  number: 2
  guidance_l_m: 30            # 5..500 (tuned; the thesis flew 50)
duration_s: 90
expect:
  status: ok
  xte_m: {max: 1.0, after_s: 45}                       # target: cross-track <= 1 m after capture
  alt_err_m: {min: -3.0, max: 3.0}
