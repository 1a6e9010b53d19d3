name: fake_sweep
scenarios: [fake_circle.yaml]
controllers:
  - {type: fake_tracker, name: lead2, options: {lookahead: 2}}
plants: [fake]
seeds: [1]
overrides: {duration_s: 2}
sweep:
  name: rate_hz
  values: [10, 20, 40]
  set:
    controller.rate_hz: [10, 20, 40]
    controller.options.lookahead: [1, 2, 4]
