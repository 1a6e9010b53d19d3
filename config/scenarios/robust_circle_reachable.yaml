# A circle every robustness case can follow statically inside its limits (8 cm at z = -0.275 m:
# at most 69 % of p_max over stiffness x0.8..1.2, actuation x0.8..1.2, masses x1.3 and the
# identified arm; tests/controllers/offset_free_test.cc, Reachability). Otherwise as robust_circle.
name: robust_circle_reachable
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
  centre_m: [0.0, 0.0, -0.275]
  radius_m: 0.08
  period_s: 10.0
  turns: 2
settle_s: 1.0
seed: 1
delay: {model: none}
initial: at_reference
metrics: {skip_s: 1.0, max_lag_s: 2.0}
