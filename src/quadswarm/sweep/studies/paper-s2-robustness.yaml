description: "Robustness around paper scenario 2: random W20, mean-wind direction, per-agent mass and inertia within +-30 %, initial positions; 1000 runs per controller"
# Around the paper's scenario 2 (figure-eight through Dryden turbulence, section VI-B). Each run
# draws: W20 uniform in 0-16 m/s (the preset has 8 m/s); the direction of the 3.6 m/s mean wind
# uniform over the full circle (the preset blows [3, 2, 0] m/s); per-agent mass and inertia
# factors uniform in 0.7-1.3 (the preset's +30 % for all agents is a corner of this box); each
# agent's initial position shifted by up to 1 m in x and in y. docs/robustness.md has the results.
base: paper-s2
changes:
  record_period_s: 0.1  # metrics from a 10 Hz record: a tenth of the memory per run
  uncertainty.mass: 0.0
  uncertainty.inertia: 0.0
controllers: [abrinftsmc, pcfsmc, drfc]
runs: 1000
seed: 2024
vary:
  disturbances.wind.dryden.w20_mps: {uniform: [0.0, 16.0]}
  disturbances.wind.mean_mps: {uniform: [-180.0, 180.0], apply: rotate_z_deg}
  uncertainty.per_agent_mass: {uniform: [-0.3, 0.3], per_agent: true}
  uncertainty.per_agent_inertia: {uniform: [-0.3, 0.3], per_agent: true}
  initial.positions_m: {uniform: [[-1.0, -1.0, 0.0], [1.0, 1.0, 0.0]], per_agent: true, apply: add}
chunk_size: 25
keep:
  - {worst: 3, by: rmse_after_transient_m}
