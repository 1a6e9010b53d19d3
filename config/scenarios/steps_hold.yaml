# Set-point steps: three points held 3 s each, then the last held.
name: steps_hold
arm: config/arms/sopra.yaml
plant: {type: cvode, step_s: 0.01, options: {rtol: 1.0e-6, atol: 1.0e-8}}
controller: {type: robust_mpc, rate_hz: 15}
reference:
  type: steps
  points: [[0.05, 0.0, -0.27], [0.0, 0.06, -0.27], [-0.04, -0.04, -0.275]]
  hold_s: 3.0
settle_s: 1.0
seed: 1
initial: straight
