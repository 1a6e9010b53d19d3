# The paper's "the quasi-static controller needs double the time of our MPC to follow the same
# trajectory, while running at the same rate": circle RMSE against the lap period, MPCs and the
# closed-loop quasi-static baseline, on CVODE with the arm file's valves and on Bullet,
# with the solve time charged as the command's delay (delay: measured). The report draws
# plots/sweep_circle__<plant>_{rmse,solve} against lap_s. 42 runs (two laps each).
name: sweep_lap_time
scenarios: [../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
  - {type: quasi_static}
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
overrides: {delay: {model: measured}}
sweep:
  name: lap_s
  values: [5, 7.5, 10, 15, 20, 30, 40]
  set: {reference.period_s: [5, 7.5, 10, 15, 20, 30, 40]}
