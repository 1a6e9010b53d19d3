# Seed scenario of the fuzz test (fuzz_test.cc): quasi-static on CVODE, half a second.
name: fuzz
arm: config/arms/sopra.yaml
plant: {type: cvode, step_s: 0.01, options: {rtol: 1.0e-6, sensor: {position_noise_m: 0.0001}}}
controller: {type: quasi_static, rate_hz: 15, options: {gain: 0.5}}
reference: {type: circle, centre_m: [0, 0, -0.26], radius_m: 0.05, period_s: 2, turns: 1}
obstacles:
  - {centre_m: [0.1, 0, -0.26], radius_m: 0.01}
duration_s: 0.5
seed: 1
delay: {model: fixed, fixed_s: 0.01}   # deterministic (measured would make outcomes timing-dependent)
metrics: {skip_s: 0, max_lag_s: 0.2}
