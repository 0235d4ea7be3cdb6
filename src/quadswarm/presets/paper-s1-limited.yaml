description: "Paper scenario 1 with realistic F450 actuator limits: rotor speed <= 1000 rad/s (36 N in total), 35 deg tilt command limit"
# Ccari et al. 2024, section VI-A, with actuator limits the paper does not have (paper-notes §10:
# its transient asks for ~71 N, about twice what an F450 gives). Fields the paper does not fix are documented choices
# (docs/scenarios.md, paper-notes §6): 100 s, 1 ms RK4, B = diag(1, 0, 0), gusts as accelerations.
duration_s: 100.0
dt_s: 0.001
record_period_s: 0.01
seed: 1
vehicle:
  preset: dji_f450
  drag: true
  gyroscopic: true
  friction: true
  actuator_limits: true
uncertainty:
  mass: 0.2
  inertia: 0.2
formation:
  shape: paper-triangle
  graph: paper-chain
  pinning: [1.0, 0.0, 0.0]
initial:
  positions_m: [[-1.0, 3.0, 0.01], [-1.0, -1.0, 0.01], [1.0, -3.0, 0.01]]
leader:
  type: circle
  radius_m: 2.5
  omega_rad_s: 0.2
  altitude_m: 3.0
disturbances:
  gusts:
    model: paper-eq62
    on_s: 15.0
    units: acceleration
controller: abrinftsmc
controller_options:
  abrinftsmc:                    # docs/abrinftsmc.md, "Actuator limits and anti-windup"
    tilt_max_deg: 35.0
    thrust_max_N: 36.0           # 4 κ_t Ω_max²
    torque_max_Nm: [2.8, 2.8, 0.3]   # roll/pitch 2 κ_t Ω_max² l/√2 ≈ 2.86 N m, yaw 2 κ_d Ω_max²
    anti_windup: true            # without it the integrals and eq 40 gains wind up: diverges at t ≈ 1.6 s
metrics:
  transient_s: 20.0
