description: "1000 followers on a 3 m square grid, 4-neighbour lattice graph, every follower also hears the leader; a large-team speed case"
# Not from the paper: the scaling case of docs/performance.md. Cost per step is linear in
# agents and edges (sparse neighbour lists): the consensus law of eq 18 over the lattice, with
# the neighbour accelerations the neighbours broadcast at the previous step (one sparse pass),
# and the record is 10 Hz to keep memory bounded.
duration_s: 10.0
dt_s: 0.001
record_period_s: 0.1
seed: 1000
uncertainty:
  random_mass: [-0.2, 0.2]
  random_inertia: [-0.2, 0.2]
formation:
  shape: grid
  n_agents: 1000
  spacing_m: 3.0
  graph: grid
  pinned_agents: all
initial:
  random_spread_m: 0.5
leader:
  type: circle
  radius_m: 2.5
  omega_rad_s: 0.2
  altitude_m: 3.0
disturbances:
  gusts:
    model: paper-eq62
    on_s: 5.0
controller: abrinftsmc
controller_options:
  abrinftsmc:
    formation_reference: consensus
    neighbour_acceleration: delayed
safety:
  flyaway_m: 500.0
metrics:
  transient_s: 8.0
