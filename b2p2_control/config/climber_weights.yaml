# Trained stair-climber network (b2p2_core.climbing); see b2p2_control/doc/stair_climbing.md
format: b2p2_climber_weights/1
name: climber_cmaes_seed1
version: cmaes-s1-g40
network:
  inputs:
  - ir_distance_m
  - chassis_inclination_rad
  hidden: 5
  activation: tanh(k_hidden x)
  output: clip(k_out x, max(-out_limit, out_min), out_limit) = theta command (rad)
  k_hidden: 2.0
  k_out: 1.0
  d_ref: 0.8
  d_scale: 0.4
  beta_scale: 0.5
  out_limit: 1.5707963267948966
  out_min: 0.0
  beta_min: 0.0
weights:
- -0.733796843486862
- -0.905547586034543
- -0.47458069928319846
- 0.5687968507565915
- 0.8233162927653206
- 0.8365443335336361
- 0.6917550302170726
- -0.040280352374540085
- 0.37540099541112104
- 0.1849068159849296
- 0.987869914817802
- 0.26104030775480974
- 0.033897210584770104
- 0.16557235386500918
- 0.3392383359838708
provenance:
  created: '2026-12-14T02:55:49+00:00'
  git: 245b6ff
  python: 3.11.7
  method: cmaes
  seed: 1
  generations: 40
  population: 100
  best_fitness: 256.79814195762657
  fitness: 256.79814195762657
  training_stairs:
  - thesis_training
  - curb_025
  fresh_random_per_generation: 0
  validation_stairs: 24
  validation_success: 1.0
  command: train_climber --method cmaes --seed 1 --generations 40 --workers 2 --no-progress
    --out b2p2_control/config/climber_weights.yaml --plot b2p2_control/doc/images/learning_cmaes_seed1.png
