description: "Twelve followers on a 12-hop one-way chain, figure-eight leader, independent Dryden wind per agent (W20 = 15 m/s), +30 % mass and inertia"
# How a disturbance travels along a chain (docs/graphs.md): follower i listens to follower
# i - 1 only, follower 1 to the leader. Each follower meets its own turbulence realization
# (wind.shared: false) of W20 = 15 m/s around the paper-s2 mean wind of (3, 2, 0) m/s.
duration_s: 100.0
dt_s: 0.001
record_period_s: 0.01
seed: 13
uncertainty:
  mass: 0.3
  inertia: 0.3
formation:
  shape: line
  n_agents: 12
  spacing_m: 2.0
  graph: chain
  pinned_agents: [1]
initial:
  altitude_m: 0.01
leader:
  type: figure-eight
  radius_m: 2.5
  omega_rad_s: 0.2
  altitude_m: 3.0
disturbances:
  wind:
    mean_mps: [3.0, 2.0, 0.0]
    dryden:
      w20_mps: 15.0
      altitude_m: 3.0
    drag_per_m: 0.04
    shared: false
    sample_period_s: 0.01
controller: abrinftsmc
metrics:
  transient_s: 20.0
