# planner's parameters, the one source of their defaults: `planner --list-parameters` prints
# them; the shipped config/planner.yaml is checked against this file by the suite.
# name: default, description (units), range [lo, hi] of a number (none: any value).

robots_file:
  default: ''
  description: named configurations YAML ('' = share/b2p2_planning/config/robots.yaml)

cache_dir:
  default: ''
  description: paving cache directory ('' = $B2P2_CACHE_DIR/planning or ~/.cache/b2p2/planning)

precompute:
  default: ''
  description: comma-separated named configurations to pave at start-up

default_epsilon:
  default: 0.015625
  description: precision of inline configurations when the request says 0 (relative width)
  range: [0.000244140625, 0.5]

min_epsilon:
  default: 0.001953125
  description: finest precision a request may ask for (bounds the paving time)
  range: [0.000244140625, 0.5]

max_planners:
  default: 8
  description: pavings kept in memory (LRU)
  range: [1, 64]

cluster_size:
  default: 16
  description: mean boxes per cell of the hierarchical A*'s cluster grid
  range: [2, 4096]

max_stages:
  default: 3
  description: 'largest robot.stages of an inline configuration (envelopes grow factorially: 74 for 3 stages, 16 036 for 6); beyond: MALFORMED_REQUEST ''too large'''
  range: [1, 5]

max_paving_boxes:
  default: 20000000
  description: 'boxes one paving may evaluate in total (work and memory bound); beyond: MALFORMED_REQUEST ''too large'''
  range: [1000, 200000000]

max_paving_seconds:
  default: 60.0
  description: 'wall time one paving may take (it blocks the service meanwhile), s; beyond: MALFORMED_REQUEST ''too large'''
  range: [0.1, 3600.0]

max_paving_memory_mb:
  default: 4096.0
  description: memory one paving may use, MiB (lowers max_paving_boxes by the estimated bytes per box)
  range: [16.0, 262144.0]

diagnostics_period:
  default: 1.0
  description: period of /diagnostics, s
  range: [0.1, 60.0]

paving_wait:
  default: 1.0
  description: 's a request waits for the paving of its configuration (done in a worker process); beyond: PAVING_IN_PROGRESS, retry. Requests of paved configurations are answered meanwhile'
  range: [0.0, 60.0]

paving_method:
  default: sivia
  description: '''sivia'' (union SIVIA, Algorithm 2) or ''contractors'' (per-envelope Algorithm 3 with forward-backward contractors, merged; slower); anything else: error, sivia'
