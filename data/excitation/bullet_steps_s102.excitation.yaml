# What made bullet_steps_s102.csv (softmpc excite)
excitation:
  plant_name: "bullet"
  plant: "bullet"
  plant_config: "config/plants/bullet.yaml"
  arm: "config/arms/sopra.yaml"
  kind: "steps"
  seed: 102
  duration_s: 30
  sample_time_s: 0.02
