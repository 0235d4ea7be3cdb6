description: "Six followers take off from the ground into a hexagon on a bidirectional ring, one pinned, +30 % mass and inertia, Dryden wind"
# Not from the paper: the ground of docs/faults.md. The followers rest on the ground (z = 0)
# below their formation slots until their thrust lifts them; touching down faster than 3 m/s
# would be a crash.
duration_s: 60.0
dt_s: 0.001
record_period_s: 0.01
seed: 6
uncertainty:
  mass: 0.3
  inertia: 0.3
formation:
  shape: polygon
  n_agents: 6
  radius_m: 2.0
  graph: ring
  pinning: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
initial:
  altitude_m: 0.0
  random_spread_m: 0.5
leader:
  type: circle
  radius_m: 2.5
  omega_rad_s: 0.2
  altitude_m: 3.0
disturbances:
  wind:
    mean_mps: [2.0, 1.0, 0.0]
    dryden: {w20_mps: 6.0, altitude_m: 3.0}
    drag_per_m: 0.04
    shared: true
controller: abrinftsmc
ground: {height_m: 0.0, friction: 0.6, crash_speed_mps: 3.0}
metrics:
  transient_s: 20.0
