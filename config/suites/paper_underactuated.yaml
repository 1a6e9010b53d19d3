# Figure "underactuated" (the paper's "MPC would also allow to control underactuated robots"):
# the plant is SoPrA with 2 PCC sections per segment (config/arms/sopra_underactuated.yaml: 8
# curvature coordinates, the same 6 chambers, 4 pseudo-pressures). Scenario underactuated_circle:
# the controllers predict with that model; scenario circle: with the one-section model, the
# plant's arm file given as plant.options.mismatch.arm_file. CVODE with the arm file's valves,
# and Bullet (its many-link arm is the same for either model). The mocap frames are the segment
# ends only; the estimator fits the two sections of a segment to its end pose. The solve time is
# charged as the command's delay (delay: measured), as in the sweeps.
# Claim per MPC and plant: with the underactuated model, RMSE <= 1/2 quasi-static RMSE.
name: paper_underactuated
scenarios: [../scenarios/underactuated_circle.yaml, ../scenarios/circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
  - {type: quasi_static}
plants:
  - {type: cvode, name: cvode_4sections,
     options: {rtol: 1.0e-6, atol: 1.0e-8,
               mismatch: {arm_file: ../arms/sopra_underactuated.yaml}}}
  - {type: bullet, options: {mismatch: {arm_file: ../arms/sopra_underactuated.yaml}}}
overrides: {delay: {model: measured}}
