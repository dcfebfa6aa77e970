# Trained stair-climber network (b2p2_core.climbing); see b2p2_control/doc/stair_climbing.md
format: b2p2_climber_weights/1
name: climber_ga_seed0
version: ga-s0-g40
network:
  inputs:
  - ir_distance_m
  - chassis_inclination_rad
  hidden: 5
  activation: tanh(k_hidden x)
  output: clip(k_out x, +-out_limit) = theta command (rad)
  k_hidden: 2.0
  k_out: 1.0
  d_ref: 0.8
  d_scale: 0.4
  beta_scale: 0.5
  out_limit: 1.5707963267948966
weights:
- 0.37689346114188016
- 0.7550578117435922
- 0.6613885310354619
- -0.24934834616919788
- -0.8244642264810265
- 0.9410266831819294
- 0.337726358520928
- -0.7170348715433923
- 0.4115748310645939
- 0.8122385498462956
- 0.25821630307941845
- -0.3046845285065578
- 0.6454125603630039
- 0.7807241565670258
- -0.423157571137579
provenance:
  created: '2026-12-13T18:14:04+00:00'
  git: 967938c
  python: 3.11.7
  method: ga
  seed: 0
  generations: 40
  population: 100
  best_fitness: 246.06901157821952
  training_stairs:
  - thesis_training
  command: train_climber --compare --generations 40 --seed 0 --out /tmp/cmp0_weights.yaml
    --plot /tmp/compare0.png --json /tmp/cmp0.json --no-progress
