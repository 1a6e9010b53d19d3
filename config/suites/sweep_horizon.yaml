# Horizon at 15 Hz: the paper's N = 7 (0.47 s of preview) was a hardware limit. RMSE and p99
# solve time against N for the MPCs on CVODE with the arm file's valves and on Bullet,
# the solve time charged as the command's delay (delay: measured). The report draws
# plots/sweep_circle__<plant>_{rmse,solve} against horizon. 28 runs.
name: sweep_horizon
scenarios: [../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
overrides: {delay: {model: measured}}
sweep:
  name: horizon
  values: [3, 5, 7, 10, 15, 30, 50]
  set: {controller.options.horizon: [3, 5, 7, 10, 15, 30, 50]}
