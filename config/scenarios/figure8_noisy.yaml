# A figure-8 with motion-capture noise and a 20 % softer plant than the controller's model:
# robustness to sensing and parameter mismatch.
name: figure8_noisy
arm: config/arms/sopra.yaml
plant:
  type: cvode
  step_s: 0.01
  options:
    rtol: 1.0e-6
    atol: 1.0e-8
    mismatch: {stiffness_scale: 0.8}
    sensor: {position_noise_m: 0.0005, rotation_noise_rad: 0.002, pressure_noise_pa: 100.0}
controller:
  type: robust_mpc
  rate_hz: 15
reference:
  type: figure8
  centre_m: [0.0, 0.0, -0.26]
  width_m: 0.16
  height_m: 0.08
  period_s: 12.0
  turns: 1
settle_s: 1.0
seed: 1
delay: {model: measured}       # commands act after the real solve time
metrics: {skip_s: 1.0}
