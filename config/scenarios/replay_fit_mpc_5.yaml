# A replay of the lab's closed-loop run data/sopra/MPC_logger_5.csv, one of the five logs the twin
# and the identified arm are fitted on (not a check of the twin: the held-out runs are
# replay_mpc_{6,fast2,hor73,longtime2}.yaml): its reference (x_ref, y_ref, z_ref against
# timestamp, linear between the logged rows) tracked from the configuration the real run began in,
# at the log's rate (20 Hz), on the twin of the real arm (config/plants/twin.yaml). 31.9 s: the log's
# length. The figure twin_damping (config/suites/paper_twin_damping.yaml) fits the twin's damping
# on these replays.
name: replay_fit_mpc_5
arm: config/arms/sopra_mirrored.yaml
plant:
  type: twin
  step_s: 0.01
estimator: {type: default}
controller:
  type: robust_mpc
  rate_hz: 20
reference:
  type: recorded
  file: ../../data/sopra/MPC_logger_5.csv   # relative to this file
  time_column: timestamp
  columns: [x_ref, y_ref, z_ref]
initial: {from_log: ../../data/sopra/MPC_logger_5.csv}
duration_s: 31.9
seed: 1
delay: {model: none}
metrics: {skip_s: 1.0, max_lag_s: 2.0}
