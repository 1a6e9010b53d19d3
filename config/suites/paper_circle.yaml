# Figure "circle": the MPC family vs the quasi-static baseline at the same rate (15 Hz) and period
# (10 s per lap). Plants: CVODE with ideal valves (the paper's simulation, which had no pressure
# dynamics: the arm file with ideal valves, for the plant and the controllers' model alike), CVODE
# with the valves of config/arms/sopra.yaml (the lab's round values, 60 ms lag + 40 ms dead time;
# the per-chamber fit on data/sopra/valve_step_log.csv gives lag 41-52 ms and dead time 39-56 ms,
# the same mean delay), and Bullet.
# Claim checked per MPC and plant: MPC RMSE <= 1/2 quasi-static RMSE.
name: paper_circle
scenarios: [../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
  - {type: quasi_static}
plants:
  - {type: cvode, name: cvode_ideal_valves, arm: ../arms/sopra_ideal_valves.yaml,
     options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
