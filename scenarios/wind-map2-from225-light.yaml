# Map II in a 5 m/s wind from 225 deg (its worst direction for XTE), light turbulence, fcc sensors.
name: wind-map2-from225-light
description: "Map II in a 5 m/s wind from 225 deg (its worst direction for XTE), light turbulence, fcc sensors."
origin: {lat_deg: 37.20, lon_deg: 126.83, alt_m: 0.0}   # zero LLH near the Hwaseong test site (thesis 5.2)
map:
  extent_ne_m: [[0, 0], [1000, 1000]]
  no_fly:
    - {name: l-block, polygon_ne_m: [[250, 250], [250, 450], [330, 450], [330, 330], [450, 330], [450, 250]]}
    - {name: tower-west, circle: {center_ne_m: [640, 280], radius_m: 70}}
    - {name: apron-works, polygon_ne_m: [[520, 450], [520, 600], [650, 600], [650, 450]]}
    - {name: tower-east, circle: {center_ne_m: [800, 700], radius_m: 60}}
    - {name: highway-works, polygon_ne_m: [[300, 650], [420, 600], [480, 760], [360, 820]]}
    - {name: mast, circle: {center_ne_m: [150, 600], radius_m: 60}}
start: {pos_ne_m: [100, 150], alt_m: 100, heading_deg: 30, airspeed_mps: 13}
goal: {pos_ne_m: [900, 850]}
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
  from_deg: 225             # direction it blows FROM, clockwise from north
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
