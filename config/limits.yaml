# Work limits of one run. A run beyond any `max_` below is refused before anything
# is written, with an estimate of its time and memory; `--allow-large` runs it anyway (the
# estimate is printed). Hard bounds that --allow-large does not lift: 1e9 samples, 1e12 plant
# steps per run (scenario.h).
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
