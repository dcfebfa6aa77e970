# Trained stair-climber network (b2p2_core.climbing); see b2p2_control/doc/stair_descent.md
format: b2p2_climber_weights/1
name: descender_ga_seed1
version: ga-s1-g40
network:
  inputs:
  - ir_distance_m
  - chassis_inclination_rad
  hidden: 5
  activation: tanh(k_hidden x)
  output: clip(out_offset + k_out x, max(-out_limit, out_min), out_limit) = theta command (rad)
  k_hidden: 2.0
  k_out: 1.0
  d_ref: 0.8
  d_scale: 0.4
  beta_scale: 0.5
  out_limit: 1.5707963267948966
  out_min: -1.5707963267948966
  beta_min: -.inf
  out_offset: -0.5235987755982988
weights:
- -0.44573333025602
- -0.3463402465626364
- 0.08002241019293832
- 0.4439888241534662
- -0.3833620989288389
- 0.16276457974323932
- -0.4575727021601541
- 0.057178526520043294
- -0.32805947330214535
- 0.1411291959049965
- -0.3262047466176192
- -0.08619142660096113
- -0.5952836628164364
- 0.3336836310769935
- 0.04522582304939449
provenance:
  created: '2026-12-25T02:38:03+00:00'
  git: d03faa1
  python: 3.11.7
  method: ga
  seed: 1
  generations: 40
  population: 100
  best_fitness: 245.03690970222252
  task: descend
  fitness: 244.67794956450518
  training_stairs:
  - thesis_training
  - curb_025
  - 6x0.23x0.17
  fresh_random_per_generation: 0
  validation_stairs: 24
  validation_success: 0.9583333333333334
  command: train_climber --descend --compare --generations 40 --seed 1 --out b2p2_control/config/descent_weights.yaml
    --plot b2p2_control/doc/images/descent_training.png
