# The paper's unreachable square (its figure of the square): 0.24 m side at constant height
# z = -0.24 m, outside SoPrA's workspace. The MPC knows the reference ahead (preview over its
# horizon) and should turn every corner without overshooting it (metrics.h: corner_overshoot_m).
name: square
arm: config/arms/sopra.yaml
plant:
  type: cvode
  step_s: 0.01
  options: {rtol: 1.0e-6, atol: 1.0e-8}
controller:
  type: robust_mpc
  rate_hz: 15
  options: {horizon: 7}
reference:
  type: square
  centre_m: [0.0, 0.0, -0.24]
  side_m: 0.24
  period_s: 20.0               # 5 s per edge
  turns: 1
settle_s: 1.0
seed: 1
initial: at_reference
metrics: {skip_s: 1.0}
