name: fake_square
arm: config/arms/sopra.yaml
plant: {type: fake, step_s: 0.02, options: {tau_s: 0.1}}
controller: {type: fake_tracker, rate_hz: 10, options: {lookahead: 1}}
reference: {type: square, centre_m: [0, 0, -0.25], side_m: 0.06, period_s: 8}
settle_s: 1
