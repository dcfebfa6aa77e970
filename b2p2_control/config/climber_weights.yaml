# Trained stair-climber network (b2p2_core.climbing); see b2p2_control/doc/stair_climbing.md
format: b2p2_climber_weights/1
name: climber_ga_seed0
version: ga-s0-g40-bench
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
- -0.09386250933728002
- 0.030320733805284217
- -0.7221366417596049
- 0.9502905420933727
- -0.13337332802591995
- 0.7168706511083744
- -0.005154609024762058
- 0.5471124566185981
- 0.12280153510044589
- 0.6875686988880536
- -0.2054073119113058
- 0.6424532121558448
- -0.7747726689188856
- 0.6262462368813049
- -0.423157571137579
provenance:
  created: '2026-12-13T18:55:51+00:00'
  git: db65e45
  python: 3.11.7
  method: ga
  seed: 0
  generations: 40
  population: 100
  best_fitness: 247.82247674299904
  training_stairs:
  - thesis_training
  fresh_random_per_generation: 0
  command: ./b2p2 bench climbing --seeds 5 (tests/benchmarks/bench_climbing.py)
  selection: 'best of the benchmark''s runs: thesis real+training climbed, then random-stair
    success, then grid'
  quasi_static:
    grid_success: 12
    grid_tipovers: 3
    random_success: 0.82
    random_tipovers: 36
    random_set: random_stairs(200, seed=424242)
