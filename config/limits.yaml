# Work limits of one run, and of the input files `identify` and `simulate --schedule` read. A
# run or an input beyond any `max_` below is refused before anything is written or read, with an
# estimate of its time and memory; `--allow-large` runs it anyway (the estimate is printed).
# Hard bounds that --allow-large does not lift: 1e9 samples, 1e12 plant steps per run
# (scenario.h).
max_samples: 1000000          # control steps (log rows) of one run: duration_s * rate_hz
max_plant_steps: 50000000     # plant integration steps of one run: duration_s / plant.step_s
max_horizon: 100              # controller.options.horizon (prediction steps)
max_links_per_segment: 50     # plant.options.links_per_segment (bullet)
max_sections: 16              # PCC sections of the arm (all segments)
max_estimated_s: 86400        # estimated compute time of one run
max_estimated_bytes: 4.0e9    # estimated memory of one run's log
# Rough costs for the estimate (this machine class, Release build), scaled linearly with the
# arm's sections (reference: 2), the bullet links per segment (reference: 8) and the horizon
# (reference: 7).
plant_step_cost_s: {cvode: 5.0e-5, bullet: 1.0e-4, default: 5.0e-5}
controller_step_cost_s: {quasi_static: 5.0e-4, osc: 1.0e-4, inverse_dynamics: 1.0e-4,
                         curvature_pid: 1.0e-4, default: 0.015}
bytes_per_sample: 600
# Input files, counted (one pass at disk speed) before they are read.
max_log_rows: 1000000         # rows of all the logs one `identify` reads (--log, --validate,
                              # --valve-log): as many as the longest run log max_samples allows
max_schedule_rows: 1000000    # rows of a `simulate --schedule` file
# identify's costs by --fit, measured on this machine class (Release, default options; the
# estimate falls towards half as --max-iterations goes from 100 to 0): per log row, per second
# of logged time (the arm fits and their prediction report integrate the arm over the log; the
# twin's disturbance and latency fits many times over) and memory per row. The twin's
# --valve-log costs as `pressure`. Measured: pressure 4.8 s and 48 MB for 1e5 rows; dynamics
# 20.5 s for 3000 rows of 210 s, 65 MB for 30000 rows; twin 261 s for the lab's logs; koopman
# 0.11 s for the 3722 rows (219 s) of data/sopra's nine closed-loop logs.
log_row_cost_s: {pressure: 5.0e-5, dynamics: 1.1e-3, twin: 1.0e-3, koopman: 3.0e-5, default: 1.1e-3}
log_second_cost_s: {pressure: 0, dynamics: 0.08, twin: 2.0, koopman: 0, default: 2.0}
log_row_bytes: {pressure: 400, dynamics: 2000, twin: 2000, default: 2000}
