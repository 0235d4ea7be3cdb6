# Six followers in a regular hexagon on a bidirectional ring graph, following a leader on a
# sum-of-sines path (docs/scenarios.md). Followers 1 and 4 (opposite vertices) hear the leader.
description: "Six followers, hexagon of radius 2 m on a ring graph, two pinned, sinusoid leader"
duration_s: 60.0
dt_s: 0.001
record_period_s: 0.01
seed: 11
uncertainty:
  mass: 0.1                      # +10 % mass and inertia on every follower
  inertia: 0.1
formation:
  shape: polygon                 # regular hexagon, first vertex on +y, counter-clockwise
  n_agents: 6
  radius_m: 2.0                  # circumradius; a hexagon's side equals it (2 m)
  graph: ring                    # i listens to i-1 and i+1 (mod 6)
  pinning: [1.0, 0.0, 0.0, 1.0, 0.0, 0.0]
initial:
  altitude_m: 0.01               # on the ground below their slots ...
  random_spread_m: 0.5           # ... give or take 0.5 m in x and y
leader:
  type: sinusoids                # per axis: offset + rate t + Σ amplitude sin(omega t + phase)
  axes:
    x:
      terms: [{amplitude: 3.0, omega_rad_s: 0.15}]
    y:
      offset: 0.5
      terms: [{amplitude: 2.0, omega_rad_s: 0.3, phase_rad: 1.5707963267948966}]
    z:                           # set z: a missing axis is 0 (on the ground)
      offset: 3.5
      terms: [{amplitude: 0.5, omega_rad_s: 0.2}]
disturbances:
  gusts:
    model: paper-eq62
    on_s: 20.0
controller: abrinftsmc
metrics:
  transient_s: 20.0
