# Figure "baselines_twin": the paper's "at 50 Hz MPC matches other controllers" on the twin of the
# real arm (plants/twin_plant.h, docs/twin.md; not yet validated against the real runs): the
# paper circle (robust_circle: the mirrored arm the twin's logs use), the MPCs at 50 Hz (N = 25)
# against the lab's osc (at its 80 Hz and at 50 Hz) and inverse_dynamics (its 50 Hz), with the
# quasi-static baseline, the controllers given the nominal model; three seeds of the twin's
# disturbance and noise. Claim: the best MPC at 50 Hz RMSE <= each lab controller's (reported
# whichever way it comes out; docs/baselines.md).
name: paper_baselines_twin
scenarios: [../scenarios/robust_circle.yaml]
controllers:
  - {type: robust_mpc, name: robust_mpc_50hz, rate_hz: 50, options: {horizon: 25}}
  - {type: pressure_mpc, name: pressure_mpc_50hz, rate_hz: 50, options: {horizon: 25}}
  - {type: osc, rate_hz: 80}
  - {type: osc, name: osc_50hz, rate_hz: 50}
  - {type: inverse_dynamics, rate_hz: 50}
  - {type: quasi_static}
plants:
  - {type: twin, step_s: 0.01}
seeds: [1, 2, 3]
