# Fault injection: the paper's circle (one lap) with every sensor, estimator and
# valve fault of experiments/faults.h in turn. Suites swap the controller and the plant
# (config/suites/paper_faults.yaml). SI units.
name: faults
arm: config/arms/sopra.yaml
plant:
  type: cvode
  step_s: 0.01
  options: {rtol: 1.0e-6, atol: 1.0e-8}
estimator: {type: default}
controller: {type: robust_mpc, rate_hz: 15}
reference: {type: circle, centre_m: [0.0, 0.0, -0.26], radius_m: 0.10, period_s: 10.0, turns: 1}
duration_s: 10
seed: 1
delay: {model: none}
metrics: {skip_s: 1.0, max_lag_s: 2.0}
faults:
  - {type: nan_frames, start_s: 2.0, duration_s: 0.3}         # motion capture returns NaN
  - {type: mocap_dropout, start_s: 3.0, duration_s: 0.5}      # no new frames for 0.5 s
  - {type: outlier_frames, start_s: 4.0, duration_s: 0.1, offset_m: 0.05}  # 5 cm tip outlier
  - {type: stale_estimator, start_s: 5.0, duration_s: 0.5}    # the estimate is not updated
  - {type: pressure_bias, chamber: 1, start_s: 6.0, bias_pa: 2000}  # +2 kPa sensor bias
  - {type: leaking_valve, chamber: 2, start_s: 7.0, leak_fraction: 0.3}  # 30 % leak
  - {type: stuck_valve, chamber: 0, start_s: 8.5}             # chamber 0 stuck to the end
