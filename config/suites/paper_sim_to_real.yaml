# The figure sim_to_real (softmpc paper --only sim_to_real): the lab's real closed-loop runs held
# out of every fit (data/sopra/MPC_logger_{6,fast2,hor73,longtime2}.csv; the twin and the identified
# arm were fitted on MPC_logger_{4,5,hor72,longtime1,pos51}.csv) replayed on the twin: each log's
# reference, from the configuration the real run began in, at its rate, by the paper's robust
# tube MPC as the lab ran it (the lab's code, srl-ethz/3d-soft-trunk branch MPC, MPC_robust: N = 7,
# tip weight 5e2, q̇ weight 1e-4, input weights 1e-10 per mbar², |Δu| ≤ 20 mbar per step and the
# ±500 mbar box on the first ⌊N/4⌋ = 1 step only (its C++ integer division; the later steps are
# free), the prediction's actuation a hundredth of the arm's (its inputs in mbar went into an
# actuation matrix in N m per Pa), the initial-state boxes, q̇_N = 0, the tube
# gain from a DARE with Q = diag(1e5 I, I), R = 1e-4 I per mbar² and its correction scaled to at
# most 10 mbar, no gravity linearisation, no valve delay, no disturbance estimate, and the
# prediction without its affine term, which that code never filled in, its rate bound on the
# plan's u_0 with the tube correction added after it (rate_from: nominal), its pseudo-pressures
# scaled towards 0 at the chamber limits (saturation: radial), its q̇ the difference of two
# motion-capture frames 10 ms apart (the overrides' estimator)), its model the nominal arm
# (with the real arm's chamber order) and its tip the lab's (the end of the last segment, its
# connector left out: config/arms/sopra_lab.yaml, measured likewise by the twin). Plants: the twin over five seeds, and the twin with every
# part off (the identified arm as a cvode plant), the run the claims must fail on. Claims
# (reports/paper.h): the twin's median RMS and the median fast part of its error (its RMS between
# 1.2 and 3 Hz) within ±30 % of the real run's on every held-out log, and the real error inside the
# twin's seed spread most of the time; the identified arm fails one of the first two.
name: paper_sim_to_real
scenarios: [../scenarios/replay_mpc_6.yaml, ../scenarios/replay_mpc_fast2.yaml,
            ../scenarios/replay_mpc_hor73.yaml, ../scenarios/replay_mpc_longtime2.yaml]
controllers:
  - type: robust_mpc
    name: lab_mpc
    options:
      horizon: 7
      weights: {tip: 500.0, tip_terminal: 500.0, dq: 1.0e-4, u: 1.0e-14, du: 1.0e-14,
                initial_q: 0.0, initial_dq: 0.0}
      constraints: {du_max_pa: 2000.0, pressure_limits: box, pressure_box_pa: 50000.0,
                    pressure_steps: quarter_floor, rate_steps: pressure_steps, rate_from: nominal,
                    saturation: radial,
                    terminal_zero_velocity: true}
      tube: {weight_q: 1.0e+5, weight_dq: 1.0, weight_u: 1.0e-8, max_correction_pa: 1000.0,
             lag_check: {enabled: false}}
      linearize_gravity: false
      affine_term: false
      model_actuation_scale: 0.01   # its inputs in mbar into an actuation matrix in N m per Pa
      input_delay_s: 0
      disturbance: {enabled: false}
    per_scenario:   # the 15 Hz runs were made with the code's other rate limit, 8 mbar a step
      replay_mpc_fast2: {options.constraints.du_max_pa: 800.0}   # (its logged commands move
      replay_mpc_hor73: {options.constraints.du_max_pa: 800.0}   # 6-11 mbar a step, 20 Hz run 6
      replay_mpc_longtime2: {options.constraints.du_max_pa: 800.0}  # 18-25: docs/twin.md)
plants:   # the lab's tip for the controller (sopra_lab.yaml) and the measurement alike
  - {type: twin, name: twin, arm: ../arms/sopra_lab.yaml,
     options: {measurement: {tip_connector: false}}}
  - {type: twin, name: identified_arm, arm: ../arms/sopra_lab.yaml,
     options: {damping: {enabled: false}, arm_variation: {enabled: false},
               disturbance: {enabled: false}, valve_response: {enabled: false},
               measurement: {enabled: false, tip_connector: false}}}
seeds: [1, 2, 3, 4, 5]
overrides:   # the lab's curvature calculator: q̇ the difference of its last two motion-capture frames
  estimator: {type: default, options: {velocity: frames}}
