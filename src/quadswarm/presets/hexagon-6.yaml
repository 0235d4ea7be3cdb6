description: "Six followers in a hexagon on a bidirectional ring, one pinned to a leader on a sum-of-sines path"
duration_s: 60.0
dt_s: 0.001
record_period_s: 0.01
seed: 6
uncertainty:
  mass: 0.2
  inertia: 0.2
formation:
  shape: polygon
  n_agents: 6
  radius_m: 2.0
  graph: ring
  pinning: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
initial:
  altitude_m: 0.01
  random_spread_m: 1.0
leader:
  type: sinusoids
  axes:
    x: {offset: 0.0, rate: 0.1, terms: [{amplitude: 2.0, omega_rad_s: 0.15}]}
    y: {offset: 1.0, terms: [{amplitude: 1.5, omega_rad_s: 0.3, phase_rad: 1.0}]}
    z: {offset: 4.0, terms: [{amplitude: 0.5, omega_rad_s: 0.2}]}
disturbances:
  gusts:
    model: paper-eq62
    on_s: 15.0
controller: abrinftsmc
metrics:
  transient_s: 20.0
