# A short real closed loop for the CLI tests: quasi-static on CVODE, 3 s.
name: short_circle
arm: config/arms/sopra.yaml
plant: {type: cvode, step_s: 0.02, options: {rtol: 1.0e-6, atol: 1.0e-8}}
controller: {type: quasi_static, rate_hz: 15}
reference: {type: circle, centre_m: [0, 0, -0.26], radius_m: 0.10, period_s: 10, turns: 1}
duration_s: 3
seed: 5
