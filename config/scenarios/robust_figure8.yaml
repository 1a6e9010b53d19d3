# A figure-8 for the robustness figure: 16 cm x 8 cm at z = -0.275 m (the reachable circle's
# plane), two laps of 12 s. The curvature of the path changes sign twice per lap, which a circle
# never asks for, and its crossing lies right below the base, where the arm has to shorten in an
# S-bend: 98 % of p_max statically on the nominal arm, more with most model errors, so the
# figure holds it to "stable and no worse than quasi-static" (paper.md gives the peak per case).
# A planar figure-8 through the axis needs 80 % or more at any height from -0.26 to -0.285 m
# (scanned over the robustness cases). Otherwise as robust_circle.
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
