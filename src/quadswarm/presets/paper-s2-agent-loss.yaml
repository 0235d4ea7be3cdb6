description: "Paper scenario 2 losing follower 3 at 50 s: it stops broadcasting, its rotors stop and it falls to the ground"
# Not from the paper: paper-s2 (docs/scenarios.md) with one imperfection of docs/faults.md.
duration_s: 100.0
dt_s: 0.001
record_period_s: 0.01
seed: 2
vehicle:
  preset: dji_f450
  drag: true
  gyroscopic: true
  friction: true
  actuator_limits: false
uncertainty:
  mass: 0.3
  inertia: 0.3
formation:
  shape: paper-triangle
  graph: paper-chain
  pinning: [1.0, 0.0, 0.0]
initial:
  positions_m: [[-1.0, 4.0, 0.01], [0.01, -2.0, 0.01], [1.0, 1.0, 0.01]]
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
faults:
  agents_lost:
    - {agent: 3, at_s: 50.0, fate: fall, neighbours: repin}
ground: {height_m: 0.0, friction: 0.6, crash_speed_mps: 3.0}
