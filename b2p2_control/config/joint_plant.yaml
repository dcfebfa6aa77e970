# Parameters of b2p2_control/joint_plant (simple motor models; no track, no contact).
joint_plant:
  ros__parameters:
    rate_hz: 200.0            # integration, Hz
    publish_rate_hz: 100.0    # joint_states, Hz
    tau_tracks: 0.05          # s
    tau_front: 0.02           # s
    tau_elongation: 0.02      # s
    initial_theta: 0.0        # rad
    initial_elongation: -1.0  # m; < 0: f(initial_theta)
    command_timeout: 0.5      # s; 0 = never hold
    diagnostics_period: 1.0   # s, /diagnostics (rejected motor commands, timeout holds)
