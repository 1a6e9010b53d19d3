name: tmp_ablation
scenarios: [../scenarios/robust_circle.yaml]
controllers:
  - {type: robust_mpc}
  - {type: quasi_static}
plants:
  - {type: twin, name: no_disturbance, step_s: 0.01, options: {disturbance: {enabled: false}}}
  - {type: twin, name: no_valves, step_s: 0.01, options: {valve_response: {enabled: false}}}
  - {type: twin, name: no_measurement, step_s: 0.01, options: {measurement: {enabled: false}}}
  - {type: twin, name: no_tip_offset, step_s: 0.01, options: {measurement: {tip_offset: {enabled: false}}}}
seeds: [1, 2, 3]
