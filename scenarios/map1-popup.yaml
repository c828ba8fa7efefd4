# Map I (thesis Fig. 3.11) with a pop-up threat (thesis chapter 6, future work): a 50 m circle
# appears on the planned path 250 m ahead of the aircraft at t = 20 s; the aircraft replans from a
# committed point ahead and flies around it to the goal.
name: map1-popup
description: "Map I, mission 4, a 50 m pop-up zone on the path 250 m ahead at t = 20 s."
origin: {lat_deg: 37.20, lon_deg: 126.83, alt_m: 0.0}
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
  search_radius_m: 60       # R_l
  min_turn_radius_m: 60     # R_m
  heading_bins: 24
  k_phi_m_per_rad: 50
  margin_m: 15              # no-fly zones inflated by this
  time_limit_s: 1.0
mission:
  number: 4
  loiter_radius_m: 80
threats:
  zones:
    - {name: popup-sam, on_path: {ahead_m: 250, radius_m: 50}, appear_s: 20}   # 0..7200 s
  replan:
    budget_s: 0.1           # hard wall-time budget of one replan   0..10 s
    commit_margin_m: 10     # committed point = speed * budget + guidance L + this ahead
duration_s: 170
expect:
  status: ok
  reached_goal: true
  min_clearance_m: {min: 0.0}   # static zones and the pop-up zone from when it was known
  replan_count: {min: 1}
  xte_max_m: {max: 12.0}        # against the plan active at each row; inside the 15 m zone margin
  alt_err_m: {min: -3.0, max: 3.0}
