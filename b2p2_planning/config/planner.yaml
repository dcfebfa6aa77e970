# Parameters of the planner node (b2p2_planning planner). All read-only at run time.
planner:
  ros__parameters:
    robots_file: ""             # "" = share/b2p2_planning/config/robots.yaml
    cache_dir: ""               # "" = $B2P2_CACHE_DIR/planning or ~/.cache/b2p2/planning
    precompute: "b2p2"          # pave these named configurations at start-up
    default_epsilon: 0.015625   # 1/64, for inline configurations
    min_epsilon: 0.001953125    # 1/512
    max_planners: 8
    cluster_size: 16
    max_stages: 3               # inline robot.stages beyond: MALFORMED_REQUEST "too large" (74 envelopes at 3)
    max_paving_boxes: 20000000  # boxes one paving may evaluate in total (work + memory bound)
    max_paving_seconds: 60.0    # wall time of one paving (the service is blocked meanwhile), s
    max_paving_memory_mb: 4096.0  # memory of one paving, MiB (caps max_paving_boxes by bytes per box)
    diagnostics_period: 1.0
    paving_method: "sivia"      # or "contractors" (per-envelope Algorithm 3, forward-backward contractors)
