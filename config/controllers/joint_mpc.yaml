# Joint-space MPC (prior art): IK of the reference preview, then tracking of q. Defaults from
# (lab code srl-ethz/3d-soft-trunk: Q = 5e2·I3, q̇ weight 1e-4, tube boxes, 15 Hz, N = 7).
# SI units: m, rad, s, Pa. Every key is optional; the in-class defaults mirror this file.
type: joint_mpc
period_s: 0.06666666666666667   # 15 Hz
horizon: 7                      # N
weights:
  joint: 50.0                   # W = joint·I on (q_k - q_ref,k), k < N (1/rad²)
  joint_terminal: 50.0          # W_N (1/rad²)
  dq: 1.0e-4                    # S = dq·I on q̇_k (s²/rad²)
  u: 1.0e-12                    # R = u·I on u_k (1/Pa²)
  du: 3.0e-11                   # R_Δ = du·I on u_k - u_{k-1} (1/Pa²)
  initial_q: 1.0e4              # (q_0 - q_meas)² weight (1/rad²); 0 = paper (box only)
  initial_dq: 0.01              # (q̇_0 - q̇_meas)² weight (s²/rad²); small = robust to valve lag
  initial_pressure: 1.0e-8      # pressure states' (p_0 - p_meas)² weight (1/Pa²)
constraints:
  du_max_pa: 10000.0            # |u_k - u_{k-1}| and |u_0 - u_applied| per entry (Pa)
  pressure_limits: hexagon      # hexagon (exact chamber limits 0..p_max) | box
  pressure_box_pa: 50000.0      # |u| in box mode (the paper's ±50 kPa)
  pressure_steps: quarter       # quarter: k < ceil(N/4) (paper) | quarter_floor: k < max(1, floor(N/4)) (the lab's code) | all
  rate_steps: all               # rows u_k - u_(k-1): all k = 1..N-1 | pressure_steps: k = 1..the pressure steps (the lab's code)
  rate_from: applied            # |u_0 - u_prev| around the last command sent | nominal: the last plan's u_0, the tube correction added after (the lab's code)
  saturation: line              # outside the chamber limits: back along the line from the last command | radial: scaled towards 0 (the lab's code)
  terminal_zero_velocity: true  # q̇_N = 0
  initial_box_q_rad: [0.004, 0.002, 0.006, 0.006]   # |q_0 - q_meas| (lab)
  initial_box_dq_radps: [0.15, 0.15, 0.5, 0.5]      # |q̇_0 - q̇_meas| (lab)
  initial_box_pressure_pa: 2000.0                   # pressure states only
tube:
  enabled: true                 # u = u_0 + K (x_meas - x_0), K from the DARE on (A_d, B_d)
  weight_q: 1.0                 # DARE state weight on q (1/rad²)
  weight_dq: 0.01               # on q̇ (s²/rad²)
  weight_pressure: 1.0e-10      # on pressure states (1/Pa²)
  weight_u: 1.0e-10             # DARE input weight (1/Pa²)
  max_correction_pa: 5000.0     # |K (x_meas - x_0)| per entry
  dare: {max_doubling_iterations: 60, max_refinement_steps: 3, max_value_iterations: 20000,
         tolerance: 1.0e-12}
  lag_check:                    # without pressure states: K scaled by the largest alpha <= 1 keeping
    enabled: true               # the loop stable with the arm file's valves x each scale
    scales: [0.5, 1.0, 1.5, 2.0]
    max_spectral_radius: 0.97   # per control period
    bisection_steps: 8
solver:
  type: rti                     # rti: one structured QP per step (Riccati interior point, real-time
                                #   iteration) | sqp: structured QPs to convergence | ipopt: the NLP by Ipopt
  initial_guess: shifted        # each step starts from: shifted (the last plan one step on) | cold
                                #   (states at the measurement, inputs at the last command) |
                                #   zero_input (inputs 0, as the lab's code started every solve)
  # rti / sqp
  max_sqp_iterations: 30        # sqp: QPs per step at most
  rti_iterations: 1             # rti: QPs per step (the first a full step, then sqp's line search)
  split: true                   # rti: prepare the next step between steps (model, tube gain, all
                                #   but the last QP at the plan's prediction); the step itself is
                                #   then one QP from the measurement (docs/solver.md)
  split_max_q_rad: 0.05         # rti split: a measurement farther than this from the prediction
  split_max_dq_radps: 1.0       #   (per entry) is linearised at itself, unprepared
  tip_second_order: false       # rti / sqp: Gauss-Newton model of the tip cost (true: plus the PSD
                                #   part of the curvature it drops, as robust_mpc; docs/solver.md)
  step_tolerance: 1.0e-9        # sqp: converged when the step (scaled variables) is below this,
  cost_tolerance: 1.0e-12       #   or its first-order cost decrease below this (relative)
  qp: auto                      # rti / sqp QP solver: riccati (interior point, O(N)) | condensed
                                #   (dense active set on the inputs, short horizons) | auto (by
                                #   the condensed size: docs/solver.md "Condensed QP")
  qp_max_iterations: 50         # interior-point iterations per QP
  qp_tolerance: 1.0e-9          # QP residuals and duality measure, relative
  dump_qps_file: ""             # rti / sqp: append every QP solved, its start and result, to this
                                #   file (docs/solver.md, QP dumps); "": off
  dead_time: shift              # rti / sqp: the dead time's inputs placed at the stage they act on
                                #   (state size independent of the rate) | delay_line: carried in
                                #   the state (nx + m·nu at m steps of dead time); same solution
  # ipopt
  tol: 1.0e-6
  acceptable_tol: 1.0e-4
  constr_viol_tol: 1.0e-8
  max_iter: 100
  max_cpu_time_s: 1.0
  max_wall_time_s: 1.0          # Ipopt's wall-clock cap per step; rti / sqp: the Riccati QP ends
                                #   (capped) at its first iteration past it, sqp between QPs
  print_level: 0
  mu_strategy: adaptive
  hessian_approximation: exact
  warm_start_multipliers: true    # previous multipliers too (about 8 instead of 12 iterations)
  input_scale_pa: 10000.0
linearize_gravity: true         # A_c includes -B^-1 dg/dq (false: the paper's g frozen at q_meas)
gravity_fd_step_rad: 1.0e-6     # central-difference step for dg/dq
affine_term: true               # w = -B^-1 (c + g) in the prediction (false: w = 0, the lab's code)
model_actuation_scale: 1.0      # the prediction model's actuation gains times this (0.01: the lab's code, mbar into N m/Pa)
model:
  residual: ""                  # learned residual force file (identify --fit residual), added to the
                                # prediction and linearised with it each step; "": none
input_delay_s: 0.0               # command dead time modelled in the prediction (s), < horizon·period_s
disturbance:                    # offset-free MPC: disturbance estimated by a Kalman filter, held
  enabled: true                 # over the horizon (false: the paper's formulation)
  model: force_and_gain         # generalized_force | input_gain | force_and_gain
  input: measured               # no pressure states: time update with the measured pressures
  filtered_velocity: true       # start the prediction from the filter's qdot, not the finite difference
  filtered_q: false             # and from the filter's q, not the estimator's (a noisy q: set measurement_noise.q_rad)
  tip_offset: true              # take (measured tip - model tip) off the reference preview
  tip_offset_time_constant_s: 0.2
  process_noise:                # standard deviations per control step of per_period_s
    per_period_s: 0.06666666666666667   # scaled by sqrt(period / this) at another rate (0: per step)
    q_rad: 1.0e-5
    dq_radps: 1.0e-3
    pressure_pa: 10000.0        # the valve model is rough
    force_nm: 1.0e-4            # random walk of d (one number or nq); sets how fast d_hat moves
    gain: 3.0e-3                # random walk of the actuation-gain error (one number or nu)
  measurement_noise:            # standard deviations
    q_rad: 1.0e-4
    dq_radps: 1.0               # the estimator's finite-difference qdot lags: barely trusted
    pressure_pa: 300.0          # pressure sensors are accurate
  initial_force_nm: 0.01
  initial_gain: 0.1
  max_force_nm: 0.3             # |d_hat| bound (N m)
  max_gain: 0.5                 # |gain error| bound
feasibility_tolerance: 1.0e-6   # every solution must meet its constraints to this (relative)
fallback: plan                  # plan: last accepted plan's next input | hold: previous command
capped_feasibility_tolerance: 1.0e-6   # accept an iteration/time-capped iterate this feasible
ik:                             # damped least squares on the tip Jacobian
  damping: 0.01                 # λ
  max_iterations: 50
  tolerance_m: 1.0e-6
  max_step_rad: 0.2
