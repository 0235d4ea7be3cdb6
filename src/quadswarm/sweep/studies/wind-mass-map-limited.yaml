description: "wind-mass-map with realistic F450 actuator limits (36 N total thrust, 35 deg tilt) and a wider mass range, 0.7-2.1: where each controller stops being robust"
# As wind-mass-map, but the rotors saturate at 1000 rad/s (36 N in total, a thrust-to-weight
# ratio of 2.24 at the nominal mass) and ABRINFTSMC flies with the caps and the anti-windup of
# paper-s1-limited (docs/abrinftsmc.md); the baselines cap their own commands already. The mass
# factor goes to 2.1, close to the 2.24 at which the rotors cannot carry the vehicle any more.
base: paper-s2
changes:
  record_period_s: 0.1
  vehicle.actuator_limits: true
  controller_options.abrinftsmc:
    tilt_max_deg: 35.0
    thrust_max_N: 36.0
    torque_max_Nm: [2.8, 2.8, 0.3]
    anti_windup: true
controllers: [abrinftsmc, pcfsmc, drfc]
runs: 10
seed: 2026
grid:
  disturbances.wind.dryden.w20_mps: {start: 0.0, stop: 20.0, num: 5}
  uncertainty.mass: [-0.3, 0.05, 0.4, 0.75, 1.1]  # mass factor 0.7, 1.05, 1.4, 1.75, 2.1
chunk_size: 10
keep:
  - {worst: 2, by: rmse_after_transient_m}
