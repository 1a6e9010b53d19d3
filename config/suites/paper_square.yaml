# Figure "square": the unreachable square; plants as in paper_circle.
# Claim checked per MPC and plant: the tip never passes a corner by more than 5 mm along the
# incoming edge (metrics.h corner_overshoot_m).
name: paper_square
scenarios: [../scenarios/square.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
  - {type: quasi_static}
  # The lab's controllers (config/controllers/<type>.yaml): at their own rates (osc 80 Hz,
  # inverse_dynamics 50 Hz), at 50 Hz, and at the paper's 15 Hz.
  - {type: osc, rate_hz: 80}
  - {type: osc, name: osc_50hz, rate_hz: 50}
  - {type: osc, name: osc_15hz}
  - {type: inverse_dynamics, rate_hz: 50}
  - {type: inverse_dynamics, name: inverse_dynamics_15hz}
plants:
  - {type: cvode, name: cvode_ideal_valves, arm: ../arms/sopra_ideal_valves.yaml,
     options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
