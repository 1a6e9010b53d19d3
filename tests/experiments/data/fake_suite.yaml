name: fake_suite
scenarios: [fake_circle.yaml, fake_square.yaml]
controllers:
  - {type: fake_tracker, name: lead2, options: {lookahead: 2}}
  - {type: fake_tracker, name: slow, options: {rate_limit_pa: 800}}
plants: [fake]
seeds: [1, 2]
overrides: {duration_s: 3}
