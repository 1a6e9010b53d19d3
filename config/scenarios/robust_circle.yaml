# The paper circle (10 cm at z = -0.26 m, two laps of 10 s, 15 Hz) for the robustness figure. The
# controller's model is the nominal arm with the real arm's chamber order (sopra_mirrored.yaml:
# physically the nominal arm, so every scale-factor case is the same as on sopra.yaml), so that
# the arm identified from the real logs can be one of the plants. Near the edge of the workspace:
# 80 % of p_max when matched; with actuation x0.8 it cannot be followed inside the limits.
name: robust_circle
arm: config/arms/sopra_mirrored.yaml
plant:
  type: cvode
  step_s: 0.01
  options: {rtol: 1.0e-6, atol: 1.0e-8}
estimator: {type: default}
controller:
  type: robust_mpc
  rate_hz: 15
reference:
  type: circle
  centre_m: [0.0, 0.0, -0.26]
  radius_m: 0.10
  period_s: 10.0
  turns: 2
settle_s: 1.0
seed: 1
delay: {model: none}
initial: at_reference
metrics: {skip_s: 1.0, max_lag_s: 2.0}
