# The figure learned (softmpc paper --only learned; issue 33, not in the paper): the physics MPC
# (robust_mpc on the plant's arm file), the same with the learned residual force in its prediction
# (residual_mpc, `model: {residual: FILE}`), the Koopman MPC on the lifted linear model
# (koopman_mpc) and quasi-static, on the default circle and the unreachable square. Plants, with
# the controllers' physics model:
#   cvode_nominal    CVODE on config/arms/sopra.yaml, the model the same arm: matched
#   identified_arm   CVODE on the arm identified from the real logs, the model that arm: matched
#   bullet           Bullet (rigid links, twist), the model the PCC arm: mismatch
#   twin             the twin of the real arm (valves, measurement, disturbance: docs/twin.md),
#                    the model the identified arm: mismatch
# Each plant's residual and Koopman models (config/learned/<plant>_{residual,koopman}.yaml) were
# fitted by scripts/fit_learned_models.sh on open-loop excitation runs of that plant
# (data/excitation/<plant>_{multisine_s101,steps_s102}.csv, the chirp_s103 run held out; each
# log's .excitation.yaml says what made it), never on circle or square runs; the figure checks
# that (reports/learned.h) and lists the files and seeds in learned_fits.csv. On a matched plant
# the residual has only the estimator's and the smoothing's errors to learn. Claims:
# reports/paper.h. 32 runs, about 3 minutes with --jobs 2.
name: paper_learned
scenarios: [../scenarios/circle.yaml, ../scenarios/square.yaml]
controllers:
  - {type: robust_mpc}
  - type: robust_mpc
    name: residual_mpc
    per_plant:
      cvode_nominal: {options.model.residual: config/learned/cvode_nominal_residual.yaml}
      identified_arm: {options.model.residual: config/learned/identified_arm_residual.yaml}
      bullet: {options.model.residual: config/learned/bullet_residual.yaml}
      twin: {options.model.residual: config/learned/twin_residual.yaml}
  - type: koopman_mpc
    options: {horizon: 10}
    per_plant:
      cvode_nominal: {options.model.koopman: config/learned/cvode_nominal_koopman.yaml}
      identified_arm: {options.model.koopman: config/learned/identified_arm_koopman.yaml}
      bullet: {options.model.koopman: config/learned/bullet_koopman.yaml}
      twin: {options.model.koopman: config/learned/twin_koopman.yaml}
  - {type: quasi_static}
plants:
  - {type: cvode, name: cvode_nominal, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: cvode, name: identified_arm, arm: ../arms/sopra_identified.yaml,
     options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
  - {type: twin, step_s: 0.01, arm: ../arms/sopra_identified.yaml}
seeds: [1]
