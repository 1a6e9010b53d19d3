# TwinPlant: the twin of the real SoPrA (plants/twin_plant.h, docs/twin.md): the arm identified from the
# lab's real logs (data/sopra), integrated as the cvode plant integrates it, with what the real arm
# shows and the identified model leaves out, each part fitted from data/sopra and switchable
# (enabled: false turns a part off; every part off is the cvode plant on the identified arm).
# Regenerate the fitted numbers with `softmpc identify --fit twin` (identification/README.md).
# SI units: m, rad, s, Pa, N m.
# Fitted by `softmpc identify --fit twin --arm config/arms/sopra_identified.yaml --damping-scale 0.4 --valve-log data/sopra/valve_step_log.csv --log data/sopra/MPC_logger_4.csv data/sopra/MPC_logger_5.csv data/sopra/MPC_logger_hor72.csv data/sopra/MPC_logger_longtime1.csv data/sopra/MPC_logger_pos51.csv`.
# Fourth round of the two fits (docs/twin.md): the damping fit on the lab's replica with the three
# facts of its code added this round (its rate bound on the plan, its radial saturation, its
# velocity from two frames) moved 0.5 -> 0.4; the disturbance refitted with the damping at 0.4;
# the damping fit on this twin keeps 0.4 (softmpc paper --only twin_damping).
rtol: 1.0e-6
atol: 1.0e-8
mismatch: {arm_file: ../arms/sopra_identified.yaml}   # the plant's arm (relative to this file)
damping:                      # the arm's bending damping times scale: fitted in closed loop on replays
  enabled: true               # of the fit logs (softmpc paper --only twin_damping, docs/twin.md) to the
  scale: 0.4                  # real error's 2 Hz swing, which the identified damping leaves out
arm_variation:                # the arm from run to run: each segment's bending stiffness times
  enabled: true               # e^(sigma z), z drawn once per plant from its seed; sigma from the spread
  stiffness_log_std: [0.07311, 0.1184]   # of the fit logs' own stiffness fits (per segment)
disturbance:                  # the motion the identified model does not explain: a coloured
  enabled: true               # generalised force per curvature coordinate (common/coloured_noise.h)
  std_nm: [0.02715, 0.03185, 0.01462, 0.01127]                 # stationary standard deviation (N m)
  correlation_time_s: [2.492, 4.488, 0.04541, 0.3078]     # correlation time (s)
  step_s: 0.01                                 # grid it is held on (s)
residual:                     # the systematic part of it: the learned residual force r(q, dq, C p)
  enabled: false              # of `softmpc identify --fit residual` (fitted on the same logs) at the
  file: ../residuals/sopra_identified.yaml   # plant's state, held on the disturbance's grid; off:
                              # it barely moves the replays (docs/twin.md) and costs 2-3x the run time
valve_response:               # the valves as the valve log shows them, per chamber (base first)
  enabled: true
  tau_s: [0.05116, 0.07571, 0.04875, 0.0573, 0.04329, 0.05458]        # first-order lag (s)
  dead_time_s: [0.04993, 0.04055, 0.04164, 0.05576, 0.0469, 0.05533]  # dead time (s)
  overshoot: [1.252, 3, 3, 3, 1.22, 3]          # lead k: a step's command is delivered as
  overshoot_time_s: [0.002217, 0.01697, 0.002, 0.007055, 0.002151, 0.00437]  # c (1 + k e^(-t/tau_o)) before the lag
  gain: [0.962, 0.9714, 0.9724, 0.9667, 0.9758, 0.9673]               # static gain
  saturation_pa: [65000, 65000, 65000, 65000, 65000, 65000]  # highest pressure delivered (Pa)
measurement:                  # curvature as the lab's motion capture gave it
  enabled: true
  q_noise_rad: [0.006231, 0.005264, 0.01009, 0.01411]   # white noise on each measured curvature coordinate (rad)
  latency_s: 0                      # age of a measurement when it is delivered (s)
  dropout_rate_hz: 0.03056                # dropouts start as a Poisson process (1/s) ...
  dropout_mean_s: 0.2875                 # ... and last exponentially distributed times (s): the last
                                      # frame is held meanwhile
  tip_offset:                       # the logged (motion-capture) tip minus the kinematics of the logged q:
    enabled: false                  # g(q) on 1, q_i, q_i q_j (i <= j) of the measured q, plus coloured noise;
                                    # off: it would add noise the q noise already puts on the tip (docs/twin.md)
    x_m: [-0.005682, -0.02387, 0.005528, 0.02244, -0.003606, 0.02972, -0.01498, -0.07106, -0.007528, 0.01226, 0.01452, 0.006278, 0.02993, 0.00084, -0.01132]
    y_m: [0.00184, -0.005097, 0.001529, 0.009643, 0.006534, 0.01247, -0.02746, -0.03256, 0.006631, 0.01114, -0.002156, -0.02162, 0.01048, 0.01541, -0.005235]
    z_m: [0.002293, -0.00553, 0.006736, 0.0001036, -0.0003978, -0.02302, 0.004795, 0.01004, -0.01744, -0.00269, -0.0007857, -0.003984, -0.008455, 0.01508, -0.003711]
    std_m: [0.005486, 0.00691, 0.004769]   # the rest: std per axis (m)
    correlation_time_s: [0.1594, 0.1594, 0.1704]   # and its correlation time (s)
  tip_connector: true                 # false: the tip frame leaves the last connector out, as the
                                      # lab's kinematics of its logged tip (applies with enabled: false)
  tip_from_markers: true             # the tip's position from the true q (motion capture's markers), not
                                      # the noisy measured q (its rotation stays the measured q's)
  velocity_interval_s: 0.01          # each measurement carries the motion-capture frame this long before
                                      # (its own noise): the lab's curvature calculator differentiated its last
                                      # two frames at 100 Hz (an estimator with velocity: frames does)
