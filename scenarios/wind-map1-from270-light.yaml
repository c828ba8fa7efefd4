# Map I in a 5 m/s wind from 270 deg (a crosswind on the long legs), light turbulence, fcc sensors.
name: wind-map1-from270-light
description: "Map I in a 5 m/s wind from 270 deg (a crosswind on the long legs), light turbulence, fcc sensors."
origin: {lat_deg: 37.20, lon_deg: 126.83, alt_m: 0.0}   # zero LLH near the Hwaseong test site (thesis 5.2)
map:
  extent_ne_m: [[0, 0], [1000, 1000]]
  no_fly:
    - {name: hangar-block, polygon_ne_m: [[300, 200], [300, 400], [500, 400], [500, 200]]}
    - {name: tower, circle: {center_ne_m: [700, 600], radius_m: 80}}
    - {name: reed-bed, polygon_ne_m: [[620, 80], [620, 260], [760, 260], [760, 80]]}
    - {name: highway-works, polygon_ne_m: [[250, 600], [150, 800], [400, 820]]}
start: {pos_ne_m: [100, 100], alt_m: 100, heading_deg: 0, airspeed_mps: 13}
goal: {pos_ne_m: [900, 900]}
planner:
  grid_m: 20                # D_g                            0 < grid_m < search_radius_m
  search_radius_m: 60       # R_l: successors within n = R_l / D_g cells
  min_turn_radius_m: 60     # R_m                            > 0
  heading_bins: 24          # 15 deg ranges (thesis 3.2.2)   4..360
  k_phi_m_per_rad: 50      # roll-change weight (eq 3.10)   >= 0
  margin_m: 15              # no-fly zones inflated by this  >= 0
  time_limit_s: 1.0         # hard planning time limit       > 0
mission:
  number: 4                 # fly the modified A* path, then loiter at the goal
  loiter_radius_m: 80
wind:
  speed_mps: 5.0            # mean wind, the issue-5 case                      0..30
  from_deg: 270             # direction it blows FROM, clockwise from north
  turbulence: light         # Dryden MIL-F-8785C, W20 = 15 kt
sensors:
  profile: fcc              # the thesis FCC hardware: GPS 2.5 m CEP, 5 Hz, 0.1 s latency, ...
guidance:
  gps_latency_s: 0.1        # the fcc GPS latency: the FCC propagates the held, late fix   0..1
duration_s: 200             # a headwind leg needs more than the calm 150 s
expect:
  status: ok
  reached_goal: true
  xte_rms_m: {max: 3.0}     # targets of issue 5 (5 m/s wind, light turbulence, fcc sensors, JSBSim)
  xte_max_m: {max: 8.0}
  min_clearance_m: {min: 0.0}
