# Figure "circle": robust MPC vs the quasi-static baseline at the same rate (15 Hz) and period
# (10 s per lap), on both plants. Claim checked: MPC RMSE <= 1/2 quasi-static RMSE.
name: paper_circle
scenarios: [../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc, options: {horizon: 7}}
  - {type: quasi_static}
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
