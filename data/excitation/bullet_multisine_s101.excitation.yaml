# What made bullet_multisine_s101.csv (softmpc excite)
excitation:
  plant_name: "bullet"
  plant: "bullet"
  plant_config: "config/plants/bullet.yaml"
  arm: "config/arms/sopra.yaml"
  kind: "multisine"
  seed: 101
  duration_s: 30
  sample_time_s: 0.02
