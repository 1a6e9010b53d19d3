# Control rate at a fixed preview of about 0.5 s (the horizon scales with the rate; the paper's
# N = 7 at 15 Hz): the paper expects accuracy to improve with the rate up to 50 Hz. The MPCs on
# CVODE with the arm file's valves and on Bullet, the solve time charged as the command's
# delay (delay: measured), so deadline misses at high rates count. The report draws
# plots/sweep_circle__<plant>_{rmse,solve} against rate_hz. osc and inverse_dynamics (the lab's
# controllers) over the same rates. 48 runs.
name: sweep_rate
scenarios: [../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
  - {type: osc}                # the lab's controllers over the same rates (no horizon)
  - {type: inverse_dynamics}
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
overrides: {delay: {model: measured}}
sweep:
  name: rate_hz
  values: [10, 15, 20, 30, 50, 100]
  set:
    controller.rate_hz: [10, 15, 20, 30, 50, 100]
    controller.options.horizon: {values: [5, 7, 10, 15, 25, 50], controllers: [robust_mpc, pressure_mpc]}
