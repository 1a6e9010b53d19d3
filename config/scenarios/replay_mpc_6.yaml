# A replay of the lab's closed-loop run data/sopra/MPC_logger_6.csv: its reference (x_ref, y_ref,
# z_ref against timestamp, linear between the logged rows, the first row held until its 0.04 s)
# tracked from the configuration the real run began in (its first q, at rest, with its first
# commanded pressures), on the twin of the real arm (held out of its fit), by the robust tube MPC whose
# model is the nominal arm with the real arm's chamber order. 16.4 s: the log's length.
name: replay_mpc_6
arm: config/arms/sopra_mirrored.yaml
plant:
  type: twin                    # config/plants/twin.yaml: the identified arm and the twin's parts
  step_s: 0.01
estimator: {type: default}
controller:
  type: robust_mpc
  rate_hz: 20
reference:
  type: recorded
  file: ../../data/sopra/MPC_logger_6.csv   # relative to this file
  time_column: timestamp
  columns: [x_ref, y_ref, z_ref]
initial: {from_log: ../../data/sopra/MPC_logger_6.csv}
duration_s: 16.4
seed: 1
delay: {model: none}
metrics: {skip_s: 1.0, max_lag_s: 2.0}
