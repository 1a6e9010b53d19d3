# The figure twin_damping (softmpc paper --only twin_damping): the fit of the twin's damping part
# (config/plants/twin.yaml, damping.scale), in closed loop, on the fit logs only. The identified
# arm's damping comes from the short-horizon prediction of the logged q, in which the motion
# capture's noise hides the arm's 2 Hz swing; the lab's MPC makes that swing in closed loop (on
# the real arm the error of its runs has 2.5-13 mm of RMS between 1.2 and 3 Hz; on the twin with the
# identified damping 0.3-2.5 mm). Here the lab's MPC (the same replica as the figure sim_to_real,
# config/suites/paper_sim_to_real.yaml) replays four of the five fit logs (MPC_logger_pos51 holds
# a point, not a path) on the twin with the damping scaled by each value of a grid, three seeds
# each; the fit is the scale whose replays' fast part (the error's RMS between 1.2 and 3 Hz,
# median over the seeds) matches the real runs' best: the geometric mean over the logs of the
# ratio replay / real closest to 1. Claim (reports/paper.h): the shipped twin's scale is the grid's
# best. The held-out logs are not used: they are the figure sim_to_real's.
name: paper_twin_damping
scenarios: [../scenarios/replay_fit_mpc_4.yaml, ../scenarios/replay_fit_mpc_5.yaml,
            ../scenarios/replay_fit_mpc_hor72.yaml, ../scenarios/replay_fit_mpc_longtime1.yaml]
controllers:
  - type: robust_mpc
    name: lab_mpc
    options:   # as in paper_sim_to_real.yaml (docs/twin.md, "Is the replica the lab's controller?")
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
      model_actuation_scale: 0.01
      input_delay_s: 0
      disturbance: {enabled: false}
    per_scenario:   # the 15 Hz runs at 8 mbar a step, as their logged commands move
      replay_fit_mpc_hor72: {options.constraints.du_max_pa: 800.0}
      replay_fit_mpc_longtime1: {options.constraints.du_max_pa: 800.0}
plants:   # the lab's tip, as in paper_sim_to_real.yaml; `twin` is the shipped twin (its damping, 0.4)
  - {type: twin, name: damping_off, arm: ../arms/sopra_lab.yaml,
     options: {damping: {enabled: false}, measurement: {tip_connector: false}}}
  - {type: twin, name: twin, arm: ../arms/sopra_lab.yaml,
     options: {measurement: {tip_connector: false}}}
  - {type: twin, name: damping_0.5, arm: ../arms/sopra_lab.yaml,
     options: {damping: {enabled: true, scale: 0.5}, measurement: {tip_connector: false}}}
  - {type: twin, name: damping_0.3, arm: ../arms/sopra_lab.yaml,
     options: {damping: {enabled: true, scale: 0.3}, measurement: {tip_connector: false}}}
  - {type: twin, name: damping_0.25, arm: ../arms/sopra_lab.yaml,
     options: {damping: {enabled: true, scale: 0.25}, measurement: {tip_connector: false}}}
seeds: [1, 2, 3]
overrides:   # as in paper_sim_to_real.yaml: q̇ the difference of the last two motion-capture frames
  estimator: {type: default, options: {velocity: frames}}
