# Robustness figure (softmpc paper --only robustness): the plant differs from the controller's
# model. Scenarios: the paper circle (near the workspace edge), a circle every case can reach and
# a figure-8 in that circle's plane (its crossing below the base is at the edge of the workspace).
# Plants: CVODE with the arm file's valves and Bullet, each matched and with one model
# error at a time, all at once, and the arm identified from the real logs (CVODE). Controllers:
# the offset-free MPCs (defaults), the same without the disturbance estimate (the paper's
# formulation), the closed-loop quasi-static baseline and the lab's osc and inverse_dynamics at
# their own rates. Claims: reports/paper.h. 525 runs:
# about an hour on one core (use --jobs).
name: robustness
scenarios: [../scenarios/robust_circle.yaml, ../scenarios/robust_circle_reachable.yaml,
            ../scenarios/robust_figure8.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
  - {type: robust_mpc, name: robust_mpc_paper, options: {disturbance: {enabled: false}}}
  - {type: pressure_mpc, name: pressure_mpc_paper, options: {disturbance: {enabled: false}}}
  - {type: quasi_static}
  - {type: osc, rate_hz: 80}             # the lab's controllers at their own rates
  - {type: inverse_dynamics, rate_hz: 50}
plants:
  - {type: cvode, name: cvode_nominal, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: cvode, name: cvode_stiffness_08, options: {rtol: 1.0e-6, atol: 1.0e-8, mismatch: {stiffness_scale: 0.8}}}
  - {type: cvode, name: cvode_stiffness_12, options: {rtol: 1.0e-6, atol: 1.0e-8, mismatch: {stiffness_scale: 1.2}}}
  - {type: cvode, name: cvode_actuation_08, options: {rtol: 1.0e-6, atol: 1.0e-8, mismatch: {actuation_scale: 0.8}}}
  - {type: cvode, name: cvode_actuation_12, options: {rtol: 1.0e-6, atol: 1.0e-8, mismatch: {actuation_scale: 1.2}}}
  - {type: cvode, name: cvode_mass_13, options: {rtol: 1.0e-6, atol: 1.0e-8, mismatch: {mass_scale: 1.3}}}
  - {type: cvode, name: cvode_damping_05, options: {rtol: 1.0e-6, atol: 1.0e-8, mismatch: {damping_scale: 0.5}}}
  - {type: cvode, name: cvode_damping_2, options: {rtol: 1.0e-6, atol: 1.0e-8, mismatch: {damping_scale: 2.0}}}
  - {type: cvode, name: cvode_valves_07, options: {rtol: 1.0e-6, atol: 1.0e-8, valves: {scale: 0.7}}}
  - {type: cvode, name: cvode_valves_15, options: {rtol: 1.0e-6, atol: 1.0e-8, valves: {scale: 1.5}}}
  - {type: cvode, name: cvode_noise, options: {rtol: 1.0e-6, atol: 1.0e-8, sensor: {position_noise_m: 0.0005, rotation_noise_rad: 0.002, seed: 1}}}
  - {type: cvode, name: cvode_all, options: {rtol: 1.0e-6, atol: 1.0e-8, mismatch: {stiffness_scale: 1.2, actuation_scale: 0.8, mass_scale: 1.3, damping_scale: 0.5}, valves: {scale: 1.5}, sensor: {position_noise_m: 0.0005, rotation_noise_rad: 0.002, seed: 1}}}
  - {type: bullet, name: bullet_nominal, options: {}}
  - {type: bullet, name: bullet_stiffness_08, options: {mismatch: {stiffness_scale: 0.8}}}
  - {type: bullet, name: bullet_stiffness_12, options: {mismatch: {stiffness_scale: 1.2}}}
  - {type: bullet, name: bullet_actuation_08, options: {mismatch: {actuation_scale: 0.8}}}
  - {type: bullet, name: bullet_actuation_12, options: {mismatch: {actuation_scale: 1.2}}}
  - {type: bullet, name: bullet_mass_13, options: {mismatch: {mass_scale: 1.3}}}
  - {type: bullet, name: bullet_damping_05, options: {mismatch: {damping_scale: 0.5}}}
  - {type: bullet, name: bullet_damping_2, options: {mismatch: {damping_scale: 2.0}}}
  - {type: bullet, name: bullet_valves_07, options: {valves: {scale: 0.7}}}
  - {type: bullet, name: bullet_valves_15, options: {valves: {scale: 1.5}}}
  - {type: bullet, name: bullet_noise, options: {sensor: {position_noise_m: 0.0005, rotation_noise_rad: 0.002, seed: 1}}}
  - {type: bullet, name: bullet_all, options: {mismatch: {stiffness_scale: 1.2, actuation_scale: 0.8, mass_scale: 1.3, damping_scale: 0.5}, valves: {scale: 1.5}, sensor: {position_noise_m: 0.0005, rotation_noise_rad: 0.002, seed: 1}}}
  - {type: cvode, name: cvode_identified_arm, options: {rtol: 1.0e-6, atol: 1.0e-8, mismatch: {arm_file: config/arms/sopra_identified.yaml}}}
