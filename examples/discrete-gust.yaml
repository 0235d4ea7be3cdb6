name: paper-s1-discrete-gust
description: paper-s1 with a 1-cosine gust of 6 m/s along x between 30 s and 34 s
duration_s: 40.0
uncertainty: {mass: 0.2, inertia: 0.2}
initial:
  positions_m: [[-1.0, 3.0, 0.01], [-1.0, -1.0, 0.01], [1.0, -3.0, 0.01]]
disturbances:
  wind: {mean_mps: [1.0, 0.0, 0.0], drag_per_m: 0.04}
  discrete_gusts:
    - {on_s: 30.0, length_s: 4.0, wind_mps: [6.0, 0.0, 0.0]}
