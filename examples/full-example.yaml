# quadswarm scenario: every field of every section, annotated (docs/scenarios.md).
# Units are SI throughout (m, s, kg, N, rad); vectors are [x, y, z] in the world frame, z up.
# Fields marked "ignored unless ..." are accepted but only read in the case named.
name: full-example               # default: the file name without .yaml
description: "Every scenario field: paper triangle written out, eq-62 gusts as sinusoids, Dryden wind"
duration_s: 40.0                 # simulated time [s]; a whole multiple of dt_s
dt_s: 0.001                      # fixed RK4 plant step [s]
control_period_s: null           # controller sample-and-hold period [s]; null = dt_s
record_period_s: 0.01            # recording period [s]; a whole multiple of dt_s
state_layout: rows               # plant integrator layout: rows (reference) or lanes (vectorized)
seed: 7                          # the run's one numpy Generator is default_rng(seed)

vehicle:
  preset: dji_f450               # the only preset; its assumed values: docs/scenarios.md
  overrides:                     # QuadParams fields; 3-vectors as lists
    arm_length_m: 0.225          # same as the preset: shows the syntax, changes nothing
  drag: true                     # linear drag -k ν (eq 11), unknown to the controller
  gyroscopic: true               # rotor gyroscopic terms J_r ω_r (eq 11)
  friction: true                 # aerodynamic friction -k φ̇² (eq 11)
  friction_form: literal         # literal -k φ̇² (eq 11 as printed) or odd -k φ̇|φ̇|
  actuator_limits: false         # false: ideal actuators, as the paper
  allocation: torque-priority    # with limits: torques first (air mode) or thrust-priority

uncertainty:                     # true m = m (1 + p), J = J (1 + p), per agent (Remark 2)
  mass: 0.2                      # common part of p_m (scenario 1: +20 %)
  inertia: 0.2                   # common part of p_J
  per_agent_mass: [0.0, 0.05, -0.05]   # added per agent (one value per follower)
  per_agent_inertia: [0.0, 0.0, 0.0]
  random_mass: [-0.02, 0.02]     # plus U(low, high) per agent, drawn from the seed
  random_inertia: [-0.02, 0.02]

formation:
  shape: custom                  # the paper's triangle (eq 61) written out as offsets
  n_agents: 3                    # ignored unless shape is polygon, line or grid
  radius_m: 1.7320508075688772   # ignored unless shape: polygon
  spacing_m: 3.0                 # ignored unless shape is line or grid
  offsets_m:                     # δ_i0 [m], one per follower
    - [0.0, 1.7320508075688772, 0.0]
    - [-1.5, -0.8660254037844386, 0.0]
    - [1.5, -0.8660254037844386, 0.0]
  graph: custom                  # the paper's chain (eq 60) written out
  adjacency:                     # a_ij > 0: follower i listens to follower j
    - [0, 0, 0]
    - [1, 0, 0]
    - [0, 1, 0]
  pinning: [1.0, 0.0, 0.0]       # b_i: only follower 1 hears the leader (paper-notes §2)
  # pinned_agents: [1]           # the same by follower number (or all); not with pinning
  min_separation_m: 0.45         # closer offsets give a collision warning [m]

initial:
  positions_m: [[-1.0, 3.0, 0.01], [-1.0, -1.0, 0.01], [1.0, -3.0, 0.01]]
  velocities_mps: [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
  altitude_m: 0.01               # ignored unless positions_m is null
  random_spread_m: 0.1           # ± uniform spread added to x and y of every follower

leader:
  type: circle                   # eq 63: (cx + r cos ωt, cy + r sin ωt, h)
  radius_m: 2.5
  omega_rad_s: 0.2
  altitude_m: 3.0
  center_m: [0.0, 0.0]
  position_m: [0.0, 0.0, 3.0]    # ignored unless type: hover
  axes: {}                       # ignored unless type: sinusoids (examples/hexagon.yaml)

disturbances:
  gusts:
    model: sinusoids             # eq 62 term by term (same as model: paper-eq62)
    on_s: 15.0                   # zero before this instant [s]
    off_s: null                  # zero again from this instant [s]; null = never
    units: acceleration          # values are m/s² and rad/s² (eq 62's printed units)
    axes:                        # p(t) = offset + rate t + Σ amplitude sin(omega t + phase)
      x:
        offset: 0.0
        rate: 0.0
        terms:
          - {amplitude: -1.6, omega_rad_s: 0.1, phase_rad: 0.0}
          - {amplitude: 0.8, omega_rad_s: 0.44, phase_rad: 0.0}
          - {amplitude: 0.16, omega_rad_s: 1.75, phase_rad: 0.0}
          - {amplitude: 0.112, omega_rad_s: 0.28, phase_rad: 0.0}
      y:
        terms:
          - {amplitude: 1.0, omega_rad_s: 0.4}
          - {amplitude: 1.0, omega_rad_s: 0.7, phase_rad: 1.5707963267948966}  # cos 0.7t
      z:
        terms: [{amplitude: 0.8, omega_rad_s: 0.7, phase_rad: 1.5707963267948966}]
      phi:
        terms: [{amplitude: 0.02, omega_rad_s: 0.7, phase_rad: 1.5707963267948966}]
      theta:
        terms: [{amplitude: 0.02, omega_rad_s: 0.7, phase_rad: 1.5707963267948966}]
      psi:
        terms: [{amplitude: 0.02, omega_rad_s: 0.7, phase_rad: 1.5707963267948966}]
  discrete_gusts:                # 1-cosine gusts (MIL-F-8785C), any number; they add
    - on_s: 40.0                 # start [s]
      length_s: 4.0              # whole duration [s], peak at the middle
      wind_mps: [0.0, 0.0, 0.0]  # peak wind [m/s], acting through eq 64's drag (here none)
      accel_mps2: [0.0, 0.0, 0.0]  # peak acceleration [m/s²] added directly (here none)
  wind:                          # acts through quadratic drag (eq 64)
    mean_mps: [3.0, 2.0, 0.0]    # mean wind W̄ [m/s]
    dryden:                      # MIL-F-8785C low-altitude turbulence on top of it
      w20_mps: 8.0               # wind speed at 20 ft [m/s]: σ_w = 0.1 W20
      altitude_m: 3.0            # [m], clamped to [3.048, 304.8] m (10-1000 ft)
      airspeed_mps: null         # null: max(|mean_mps|, airspeed_floor_mps)
      airspeed_floor_mps: 1.0
    drag_per_m: 0.04             # K_d of eq 64 [1/m]; one value or [x, y, z]
    shared: true                 # one realization for all followers
    sample_period_s: 0.01        # wind series step [s], linearly interpolated

controller: abrinftsmc           # `quadswarm controllers` lists the names
controller_options:              # options per controller name; unnamed ones keep defaults
  abrinftsmc:                    # all options, at their defaults (paper section VI gains)
    k_xi: 1.5
    alpha1: 0.0025
    beta1: 0.0013
    alpha2: 1.2
    beta2: 4.0
    lam: 0.2
    k1: 2.0
    k2: 1.67
    k_eta: [60.0, 60.0, 5.0]
    alpha1_eta: 0.176
    beta1_eta: 0.001
    alpha2_eta: 4.4
    beta2_eta: 2.0
    lam_eta: 0.2
    k1_eta: 2.0
    k2_eta: 1.67
    gamma1: 0.05                 # adaptation rates: not in the paper (our choice)
    gamma2: 0.05
    gamma1_eta: 0.05
    gamma2_eta: 0.05
    leakage: 0.0
    sig_form: smooth             # open choices: docs/scenarios.md, paper-notes §3-4, §10
    sig_epsilon_position: 0.1
    sig_epsilon_attitude: 0.1
    formation_reference: leader-estimate   # information model: docs/graphs.md
    leader_estimate_gain: 0.5
    attitude_filter_omega_rad_s: 100.0
    attitude_filter_zeta: 1.0
    attitude_filter_init: measured
    attitude_reference_derivatives: filter
    neighbour_acceleration: delayed        # used only with formation_reference: consensus
    pitch_form: atan2
    vertical_accel_floor_mps2: 1.0
    tilt_max_deg: null
    thrust_max_N: null           # actuator limits and anti-windup: not in the paper
    torque_max_Nm: null
    anti_windup: false
    yaw_reference_rad: 0.0
    solve_max_sweeps: 1000
    solve_tolerance: 1.0e-12
  pid:                           # used only with `--controller pid`
    thrust_max_N: 36.0

safety:                          # the run stops (status "diverged") when crossed
  tilt_limit_deg: 90.0
  ground_z_m: -0.05
  flyaway_m: 100.0

metrics:
  transient_s: 20.0              # start of the "after transient" window [s]
  settling_band: 0.025           # 2.5 % band (paper Tables 2-5)
  settling_floor_m: 0.01         # smallest band half-width [m]
  settling_reference: initial    # band relative to |e(0)| (or peak: max |e|)

network:                         # imperfect communication (docs/faults.md); default: perfect
  loss:                          # per directed edge; null = none
    model: gilbert-elliott       # bursts (or bernoulli: independent losses)
    rate: 0.05                   # long-run fraction of packets lost
    mean_burst_length: 3.0       # mean consecutive lost packets (ignored by bernoulli)
  delay:                         # per edge, in control periods, delivered in order
    periods: 2                   # fixed delay D
    jitter_periods: 1            # plus U{0..J}
  schedule:                      # graphs from given times on (before: the formation's)
    - from_s: 20.0
      graph: custom              # or chain, ring, ring-directed, complete, grid
      adjacency: [[0, 0, 0], [1, 0, 0], [1, 1, 0]]   # follower 3 also hears follower 1
      pinning: [1.0, 0.0, 0.0]
      # pinned_agents: [1]       # the same by follower number; not with pinning
  cycle_s: null                  # repeat the schedule with this period; null = no
  dropouts:                      # random edge outages
    rate_per_s: 0.0              # outages per second of an edge that is up (0 = none)
    mean_outage_s: 0.5           # mean outage [s]

sensors:                         # what each follower measures of itself; null = the truth
  position: {sigma: 0.005, bias: [0.0, 0.0, 0.0]}   # [m]: white noise σ and constant bias
  velocity: {sigma: 0.01, bias: 0.0}                # [m/s]
  attitude: {sigma: 0.001, bias: 0.0}               # [rad]
  rate: {sigma: 0.002, bias: 0.0}                   # [rad/s]

faults:
  rotors:                        # at most one fault per rotor
    - agent: 2
      rotor: 1                   # 1 front-right, 2 front-left, 3 rear-left, 4 rear-right
      from_s: 30.0
      kind: effectiveness        # or stuck (at stuck_speed_radps)
      effectiveness: 0.9         # thrust and reaction torque x 0.9 ...
      ramp_s: 2.0                # ... reached over 2 s
      stuck_speed_radps: 0.0     # ignored unless kind: stuck
  agents_lost:
    - agent: 3
      at_s: 1000.0               # after the end of this run: never
      fate: land                 # or fall (rotors off)
      neighbours: repin          # its receivers listen to the leader instead (or drop)
      land_speed_mps: 0.5

ground:                          # a ground plane with contact; null = none
  height_m: 0.0                  # z of the plane [m]; safety.ground_z_m must be below it
  friction: 0.6                  # Coulomb coefficient
  crash_speed_mps: 3.0           # a touchdown faster than this is a crash
