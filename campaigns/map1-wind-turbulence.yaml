# Thesis map I: mission 4 under dispersed wind with light and moderate turbulence, the campaign that
# measures the linear surrogate against JSBSim run by run (`skyscout campaign map1-wind-turbulence
# --compare-plants`: every run drawn once and flown on both plants). Dispersions as map1-wind's
# (small-UAV Monte-Carlo practice: mean wind 0..0.5 Va, any direction, a 1-cos gust, start +/-20 m,
# heading +/-30 deg), but always turbulent: light or moderate Dryden, half and half.
name: map1-wind-turbulence
description: "Map I, mission 4 in light or moderate turbulence: 200 runs of up to 200 s, for --compare-plants."
base: ../scenarios/map1-heading0.yaml     # relative to this file
n_runs: 200                               # 1..1e6
master_seed: 20261224                     # 0..2^63-1; run seeds = SeedSequence(master).spawn(n)
wall_limit_s: 300                         # per run; a hung run is killed and recorded
overrides:                                # fixed for every run (scenario keys)
  plant: linear                           # --compare-plants flies every run on linear and on jsbsim
  duration_s: 200                         # a 6.5 m/s headwind needs ~190 s for the ~1.2 km path
  sensors: {profile: fcc}                 # thesis FCC sensors; noise and turn-on biases from each run's seed
dispersions:
  wind:
    speed_mps: {uniform: [0.0, 6.5]}      # 0..0.5 Va at 13 m/s
    from_deg: {uniform: [0, 360]}         # blowing from, clockwise from north
    turbulence: {choice: [light, moderate], weights: [0.5, 0.5]}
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
    bound: wilson
    confidence: 0.95
    percentiles:
      - {metric: xte_p95_m, percentile: 95, max: 10.0}
worst_n: 10
