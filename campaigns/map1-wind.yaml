# Thesis map I (Fig. 3.11 site, Hwaseong zero LLH): mission 4 (planned path, then loiter at the
# goal) flown under dispersed wind. Dispersions as small-UAV Monte-Carlo practice uses them
# (small-UAV Monte-Carlo practice): mean wind 0..0.5 Va, any direction, turbulence
# none/light/moderate, a 1-cos gust, start position +/-20 m and heading +/-30 deg.
name: map1-wind
description: "Map I, mission 4 under dispersed wind: 200 JSBSim runs of up to 200 s."
base: ../scenarios/map1-heading0.yaml     # relative to this file
n_runs: 200                               # 1..1e6
master_seed: 20150601                     # 0..2^63-1; run seeds = SeedSequence(master).spawn(n)
wall_limit_s: 300                         # per run; a hung run is killed and recorded
overrides:                                # fixed for every run (scenario keys)
  plant: jsbsim
  duration_s: 200                         # a 6.5 m/s headwind needs ~190 s for the ~1.2 km path
  sensors: {profile: fcc}                 # thesis FCC sensors; noise and turn-on biases from each run's seed
dispersions:
  wind:
    speed_mps: {uniform: [0.0, 6.5]}      # 0..0.5 Va at 13 m/s
    from_deg: {uniform: [0, 360]}         # blowing from, clockwise from north
    turbulence: {choice: [none, light, moderate], weights: [0.3, 0.5, 0.2]}
    gusts:
      count: {choice: [0, 1]}
      start_s: {uniform: [10, 100]}
      length_m: {uniform: [20, 120]}
      amplitude_mps: {uniform: [2, 5]}
      from_deg: {uniform: [0, 360]}
  start:
    north_offset_m: {uniform: [-20, 20]}
    east_offset_m: {uniform: [-20, 20]}
    heading_offset_deg: {uniform: [-30, 30]}
criteria:
  run:
    statuses: [ok]
    reached_goal: true
    bands:
      min_clearance_m: {min: 0.0}         # never inside an (un-inflated) no-fly zone
      xte_max_m: {max: 15.0}              # within the planner's 15 m zone margin of the path
  campaign:
    pass_rate_min: 0.90                   # compared with the Wilson 95 % lower bound
    bound: wilson_lower                   # wilson, in its old spelling (the default is clopper_pearson)
    confidence: 0.95
    percentiles:
      - {metric: xte_p95_m, percentile: 95, max: 10.0}
worst_n: 10
