# Figure "circle": the MPC family vs the quasi-static baseline at the same rate (15 Hz) and period
# (10 s per lap). Plants: CVODE with ideal valves (the paper's simulation, which had no pressure
# dynamics), CVODE with the fitted valves (60 ms lag + 40 ms dead time), and Bullet.
# Claim checked per MPC and plant: MPC RMSE <= 1/2 quasi-static RMSE.
name: paper_circle
scenarios: [../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
  - {type: quasi_static}
plants:
  - {type: cvode, name: cvode_ideal_valves,
     options: {rtol: 1.0e-6, atol: 1.0e-8, valves: {tau_s: 0.001, dead_time_s: 0.0}}}
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
