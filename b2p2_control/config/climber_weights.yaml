# Trained stair-climber network (b2p2_core.climbing); see b2p2_control/doc/stair_climbing.md
format: b2p2_climber_weights/1
name: climber_cmaes_seed0
version: cmaes-s0-g40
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
- -0.13879197985242686
- -0.4383026864420386
- 0.025466758460423025
- -0.08846516462401871
- -0.0075483505185330035
- 0.8250858194514793
- 0.35259748666732876
- -0.31829195213676664
- -0.8778706960832469
- 0.6934583653731993
- 0.2622239549782434
- 0.4633305343607331
- -0.19080503769558899
- -0.41697324769783045
- 0.24983571769759738
provenance:
  created: '2026-12-14T00:14:17+00:00'
  git: 49d9070
  python: 3.11.7
  method: cmaes
  seed: 0
  generations: 40
  population: 100
  best_fitness: 247.95836203172752
  fitness: 247.95836203172752
  training_stairs:
  - thesis_training
  - curb_025
  fresh_random_per_generation: 0
  validation_stairs: 12
  validation_success: 1.0
  command: train_climber --method cmaes --seed 0 --workers 2 --out b2p2_control/config/climber_weights.yaml
    --plot b2p2_control/doc/images/learning_cmaes_seed0.png --no-progress
