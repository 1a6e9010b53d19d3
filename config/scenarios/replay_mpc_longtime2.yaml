# A replay of the lab's closed-loop run data/sopra/MPC_logger_longtime2.csv (held out of every fit: the
# twin's and the identified arm's): its reference (x_ref, y_ref, z_ref against timestamp, linear
# between the logged rows) tracked from the configuration the real run began in, at the log's
# rate (15 Hz), on the twin of the real arm (config/plants/twin.yaml), by the robust tube MPC whose
# model is the nominal arm with the real arm's chamber order. 34.3 s: the log's length. The figure
# sim_to_real (config/suites/paper_sim_to_real.yaml) runs it with the lab's controller.
name: replay_mpc_longtime2
arm: config/arms/sopra_mirrored.yaml
plant:
  type: twin
  step_s: 0.01
estimator: {type: default}
controller:
  type: robust_mpc
  rate_hz: 15
reference:
  type: recorded
  file: ../../data/sopra/MPC_logger_longtime2.csv   # relative to this file
  time_column: timestamp
  columns: [x_ref, y_ref, z_ref]
initial: {from_log: ../../data/sopra/MPC_logger_longtime2.csv}
duration_s: 34.3
seed: 1
delay: {model: none}
metrics: {skip_s: 1.0, max_lag_s: 2.0}
