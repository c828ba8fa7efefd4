# Pop-up threats (issue 8, thesis chapter 6): map I, mission 4; a 50 m zone appears on the planned
# path 200-300 m ahead of the aircraft at a random time, in light turbulence and a mean wind of up
# to 6 m/s from any direction. The aircraft must replan around it: no zone entered (the static
# ones, and the pop-up one from the moment it is known), goal reached, in >= 99 % of the runs.
# Appear times stop at 40 s so that even with a 6 m/s tailwind (19 m/s over the ground) the zone
# lands at least 100 m short of the goal (a zone over the goal would leave no path at all).
name: popup-map1
description: "Map I, mission 4, a pop-up zone on the path at a random time: 100 JSBSim runs."
base: ../scenarios/map1-popup.yaml        # relative to this file
n_runs: 100                               # 1..1e6
master_seed: 20151208                     # run seeds = SeedSequence(master).spawn(n)
wall_limit_s: 300                         # per run; a hung run is killed and recorded
overrides:
  plant: jsbsim
  duration_s: 200                         # headwind runs need longer than the 170 s of the base
dispersions:
  wind:
    speed_mps: {uniform: [0.0, 6.0]}      # mean wind
    from_deg: {uniform: [0, 360]}         # blowing from, clockwise from north
    turbulence: light
  threats:
    appear_s: {uniform: [5, 40]}          # when the zone appears [s]
    ahead_m: {uniform: [200, 300]}        # centre this far ahead along the plan flown then [m]
    lateral_m: {uniform: [-20, 20]}       # and this far right of it [m]
criteria:
  run:
    statuses: [ok]
    reached_goal: true
    bands:
      min_clearance_m: {min: 0.0}         # never inside a zone (pop-up zones from when known)
  campaign:
    pass_rate_min: 0.99                   # issue 8 target; the point rate (100/100 has a Wilson
    bound: point                          # 95 % lower bound of only 0.963)
    confidence: 0.95
worst_n: 10
