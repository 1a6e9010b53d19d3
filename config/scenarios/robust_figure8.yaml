# A figure-8 for the robustness figure: 16 cm × 8 cm at z = -0.275 m, two laps of 12 s, inside
# the reachable circle's 8 cm radius, so every robustness case can follow it statically inside its
# limits (paper.md states the peak per case). The curvature changes sign twice per lap, which a
# circle never asks for. Otherwise as robust_circle.
name: robust_figure8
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
  type: figure8
  centre_m: [0.0, 0.0, -0.275]
  width_m: 0.16
  height_m: 0.08
  period_s: 12.0
  turns: 2
settle_s: 1.0
seed: 1
delay: {model: none}
initial: at_reference
metrics: {skip_s: 1.0, max_lag_s: 2.0}
