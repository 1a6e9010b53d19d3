# The twin of the real SoPrA (plant type `twin`, plants/twin_plant.h): the arm identified from the
# lab's real logs (data/sopra), integrated as the cvode plant integrates it, with what the real arm
# shows and the identified model leaves out, each part fitted from data/sopra and switchable
# (enabled: false turns a part off; every part off is the cvode plant on the identified arm).
# Regenerate the fitted numbers with `softmpc identify --fit twin` (identification/README.md).
# SI units: m, rad, s, Pa, N m.
rtol: 1.0e-6
atol: 1.0e-8
mismatch: {arm_file: ../arms/sopra_identified.yaml}   # the plant's arm (relative to this file)
disturbance:                  # the motion the identified model does not explain: a coloured
  enabled: true               # generalised force per curvature coordinate (common/coloured_noise.h)
  std_nm: [0.0, 0.0, 0.0, 0.0]                 # stationary standard deviation (N m)
  correlation_time_s: [0.1, 0.1, 0.1, 0.1]     # correlation time (s)
  step_s: 0.01                                 # grid it is held on (s)
valve_response:               # the valves as the valve log shows them, per chamber (base first)
  enabled: true
  tau_s: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05]        # first-order lag (s)
  dead_time_s: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05]  # dead time (s)
  overshoot: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]          # lead k: a step's command is delivered as
  overshoot_time_s: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05]  # c (1 + k e^(-t/tau_o)) before the lag
  gain: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]               # static gain
  saturation_pa: [65000, 65000, 65000, 65000, 65000, 65000]  # highest pressure delivered (Pa)
measurement:                  # curvature as the lab's motion capture gave it
  enabled: true
  q_noise_rad: [0.0, 0.0, 0.0, 0.0]   # white noise on each measured curvature coordinate (rad)
  latency_s: 0.0                      # age of a measurement when it is delivered (s)
  dropout_rate_hz: 0.0                # dropouts start as a Poisson process (1/s) ...
  dropout_mean_s: 0.0                 # ... and last exponentially distributed times (s): the last
                                      # frame is held meanwhile
