description: "Paper scenario 2: figure-eight through Dryden turbulence (wind up to ~8 m/s), +30 % mass and inertia"
# Ccari et al. 2024, section VI-B. The paper gives neither K_d nor the Dryden settings; the
# values below are documented choices (docs/scenarios.md): mean wind 3 m/s along x and 2 m/s
# along y, W20 = 8 m/s at 3 m altitude, quadratic drag K_d = 0.04 1/m (eq 64), one wind
# realization shared by the formation.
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
