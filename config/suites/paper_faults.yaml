# Figure "faults": every fault of config/scenarios/faults.yaml against robust MPC,
# pressure-state MPC and quasi-static on CVODE (the arm file's valves) and Bullet. Claims checked per
# plant: no applied command outside its limits, every run complete (no plant failure), every
# injected fault active and counted in each run's meta.json.
name: paper_faults
scenarios: [../scenarios/faults.yaml]
controllers:
  - {type: robust_mpc}
  - {type: pressure_mpc}
  - {type: quasi_static}
plants:
  - {type: cvode, options: {rtol: 1.0e-6, atol: 1.0e-8}}
  - {type: bullet}
