description: "Map of W20 0-20 m/s x mass factor 0.7-1.5 around paper scenario 2: success rate and RMSE per cell, 20 seeds per cell"
# Paper scenario 2 (figure-eight through Dryden turbulence, +30 % inertia) on a grid: W20 in
# 0, 5, 10, 15, 20 m/s (the preset has 8 m/s) times the true-to-nominal mass factor 0.7, 0.9,
# 1.1, 1.3, 1.5 (uncertainty.mass = factor - 1; the preset has 1.3). The 20 seeds of a cell give
# 20 turbulence realizations; with paired draws every cell and controller sees the same 20.
base: paper-s2
changes:
  record_period_s: 0.1  # metrics from a 10 Hz record
controllers: [abrinftsmc, pcfsmc, drfc]
runs: 20
seed: 2025
grid:
  disturbances.wind.dryden.w20_mps: {start: 0.0, stop: 20.0, num: 5}
  uncertainty.mass: {start: -0.3, stop: 0.5, step: 0.2}
chunk_size: 20
keep:
  - {worst: 2, by: rmse_after_transient_m}
