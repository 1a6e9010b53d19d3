# What made bullet_chirp_s103.csv (softmpc excite)
excitation:
  plant_name: "bullet"
  plant: "bullet"
  plant_config: "config/plants/bullet.yaml"
  arm: "config/arms/sopra.yaml"
  kind: "chirp"
  seed: 103
  duration_s: 20
  sample_time_s: 0.02
