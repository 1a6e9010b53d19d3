# The figure twin (softmpc paper --only twin): what our controllers would do on the real arm, as
# far as the twin of it (config/plants/twin.yaml) tells: the paper circle (robust_circle: 10 cm at
# z = -0.26 m, two laps of 10 s, 15 Hz) and the lab's four runs held out of the twin's fit (their
# references from where they began, at their rates), with every controller: the offset-free MPCs,
# their paper formulations (disturbance estimate off), the lab's MPC as its code ran (as in
# paper_sim_to_real.yaml) and the closed-loop quasi-static baseline, each given the model a lab
# would give it: the nominal arm with the real chamber order (the scenarios' arm) or the arm
# identified from the lab's fit logs. Three seeds of the twin. Claims (reports/paper.h): per
# scenario and model, each MPC's RMSE <= 1/2 quasi-static's, every command inside its limits.
name: paper_twin
scenarios: [../scenarios/robust_circle.yaml, ../scenarios/replay_mpc_6.yaml,
            ../scenarios/replay_mpc_fast2.yaml, ../scenarios/replay_mpc_hor73.yaml,
            ../scenarios/replay_mpc_longtime2.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
  # The offset-free MPCs with their filter told of the arm's measurement: q noise of the order
  # identify --fit twin gives (0.005-0.014 rad), the prediction from the filter's q, the
  # disturbance's random walk ten times the shipped one (the paper circle's best of 3e-4, 1e-3,
  # 2e-3: docs/twin.md); what a lab would set for a noisy motion capture.
  - {type: robust_mpc, name: robust_mpc_tuned,
     options: {disturbance: {filtered_q: true, measurement_noise: {q_rad: 0.01},
                             process_noise: {force_nm: 1.0e-3}}}}
  - {type: pressure_mpc, name: pressure_mpc_tuned,
     options: {disturbance: {filtered_q: true, measurement_noise: {q_rad: 0.01},
                             process_noise: {force_nm: 1.0e-3}}}}
  - {type: robust_mpc, name: robust_mpc_paper, options: {disturbance: {enabled: false}}}
  - {type: pressure_mpc, name: pressure_mpc_paper, options: {disturbance: {enabled: false}}}
  - type: robust_mpc
    name: lab_mpc   # the replica with its first three facts (docs/twin.md); the last three are sim_to_real's
    options:
      horizon: 7
      weights: {tip: 500.0, tip_terminal: 500.0, dq: 1.0e-4, u: 1.0e-14, du: 1.0e-14,
                initial_q: 0.0, initial_dq: 0.0}
      constraints: {du_max_pa: 2000.0, pressure_limits: box, pressure_box_pa: 50000.0,
                    pressure_steps: quarter_floor, rate_steps: pressure_steps,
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
  - {type: quasi_static}
plants:
  - {type: twin, name: twin_nominal_model, step_s: 0.01}
  - {type: twin, name: twin_identified_model, step_s: 0.01, arm: ../arms/sopra_identified.yaml}
seeds: [1, 2, 3]
