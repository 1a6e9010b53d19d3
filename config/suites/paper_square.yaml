# Figure "square": the unreachable square on both plants; MPC vs quasi-static.
# Claim checked: the MPC's tip never passes a corner by more than 5 mm along the incoming edge.
name: paper_square
scenarios: [../scenarios/square.yaml]
controllers:
  - {type: robust_mpc, options: {horizon: 7}}
  - {type: quasi_static}
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
