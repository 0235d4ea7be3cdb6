description: "Twelve followers on a two-way chain, only follower 1 pinned, paper-s2 conditions: the ill-conditioned graph of issue 10"
# The graph on which the paper's consensus law fails (docs/graphs.md): each follower listens to
# both chain neighbours, only follower 1 hears the leader, so lambda_min(L + B) = 0.0158 and
# cond(L + B) = 250. Flown with the default information model (every follower tracks its own
# distributed estimate of the leader); with formation_reference: consensus the build warns and
# the run diverges. Otherwise paper-s2: figure-eight leader, +30 % mass and inertia, the shared
# Dryden wind; the followers start on the ground below a 2 m line with a random spread of 1 m.
duration_s: 100.0
dt_s: 0.001
record_period_s: 0.01
seed: 12
uncertainty:
  mass: 0.3
  inertia: 0.3
formation:
  shape: line
  n_agents: 12
  spacing_m: 2.0
  graph: custom
  adjacency:
    - [0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [1, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0, 1, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0, 1, 0, 1, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0, 1, 0, 1, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 1, 0, 1, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0, 1, 0, 1, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0, 0, 1, 0, 1, 0, 0, 0]
    - [0, 0, 0, 0, 0, 0, 0, 1, 0, 1, 0, 0]
    - [0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 1, 0]
    - [0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 1]
    - [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0]
  pinned_agents: [1]
initial:
  altitude_m: 0.01
  random_spread_m: 1.0
leader:
  type: figure-eight
  radius_m: 2.5
  omega_rad_s: 0.2
  altitude_m: 3.0
disturbances:
  wind:
    mean_mps: [3.0, 2.0, 0.0]
    dryden:
      w20_mps: 8.0
      altitude_m: 3.0
    drag_per_m: 0.04
    shared: true
    sample_period_s: 0.01
controller: abrinftsmc
metrics:
  transient_s: 20.0
