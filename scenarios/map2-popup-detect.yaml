# Map II (thesis Fig. 4.14) with an uncertain region (thesis chapter 6): a 45 m zone sits on the
# planned path but becomes known only when the aircraft is within 150 m of its edge; the aircraft
# replans from a committed point ahead and flies around it to the goal.
name: map2-popup-detect
description: "Map II, mission 4, a 45 m zone on the path known only within 150 m of it."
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
threats:
  zones:
    # placed at t = 5 s on the plan 450 m ahead (wherever the planner routes), seen only from 150 m
    - {name: uncertain-region, on_path: {ahead_m: 450, radius_m: 45}, appear_s: 5, detect_range_m: 150}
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
