# Figure "circle": the MPC family vs the quasi-static baseline at the same rate (15 Hz) and period
# (10 s per lap). Plants: CVODE with ideal valves (the paper's simulation, which had no pressure
# dynamics: the arm file with ideal valves, for the plant and the controllers' model alike), CVODE
# with the valves of config/arms/sopra.yaml (the lab's round values, 60 ms lag + 40 ms dead time;
# the per-chamber fit on data/sopra/valve_step_log.csv gives lag 41-52 ms and dead time 39-56 ms,
# the same mean delay), and Bullet.
# Claims checked per MPC and plant: MPC RMSE <= 1/2 quasi-static RMSE; the best MPC at 50 Hz
# RMSE <= osc's and inverse_dynamics' at 50 Hz and at their own rates (the 15 Hz runs of the
# lab's controllers are the paper's conditions, reported, not claimed).
name: paper_circle
scenarios: [../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
  - {type: quasi_static}
  # The paper's "at 50 Hz MPC matches other controllers": the MPCs at 50 Hz (N = 25, the same
  # 0.5 s preview as N = 7 at 15 Hz) against the lab's controllers below.
  - {type: robust_mpc, name: robust_mpc_50hz, rate_hz: 50, options: {horizon: 25}}
  - {type: pressure_mpc, name: pressure_mpc_50hz, rate_hz: 50, options: {horizon: 25}}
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
