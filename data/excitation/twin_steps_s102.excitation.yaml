# What made twin_steps_s102.csv (softmpc excite)
excitation:
  plant_name: "twin"
  plant: "twin"
  plant_config: "config/plants/twin.yaml"
  arm: "config/arms/sopra_identified.yaml"
  kind: "steps"
  seed: 102
  duration_s: 30
  sample_time_s: 0.02
