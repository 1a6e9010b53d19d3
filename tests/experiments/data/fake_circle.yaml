# A scenario for the fake plant and controller of tests/experiments/fakes.h.
name: fake_circle
arm: config/arms/sopra.yaml
plant: {type: fake, step_s: 0.01, options: {tau_s: 0.2, noise_m: 0.001}}
controller: {type: fake_tracker, rate_hz: 10, options: {lookahead: 2}}
reference: {type: circle, centre_m: [0, 0, -0.25], radius_m: 0.05, period_s: 4, turns: 1}
obstacles:
  - {centre_m: [-0.05, 0, -0.25], radius_m: 0.01}
duration_s: 5
seed: 3
