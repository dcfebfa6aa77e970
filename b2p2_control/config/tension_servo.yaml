# Parameters of b2p2_control/tension_servo (thesis Fig. 3.5). Units SI. The node declares
# each with a description and a range; `tension_servo --list-parameters` prints them.
# Documentation: b2p2_control/doc/tension_servo.md.
tension_servo:
  ros__parameters:
    rate_hz: 100.0                 # control loop and actuators/command, Hz
    state_rate: 20.0               # front_part/state, Hz (and at once when mode, hold, limits or violations change)
    theta_rate_max: 1.0            # rad/s, the front motor's limit in b2p2.yaml
    elongation_rate_max: 0.05      # m/s, the lead screw's limit in b2p2.yaml
    perimeter_margin: 0.0005       # m kept inside [L_min, L_max]: encoder noise + model error
    feedback_latency: 0.03         # s: joint_states age + command transport covered by the guarantee
    joint_timeout: 0.2             # s without joint_states: all four motors hold
    command_timeout: 0.5           # s without front_part/command: front motors hold (0 = never)
    cmd_vel_timeout: 0.5           # s without cmd_vel: tracks hold (0 = never)
    tensioned_theta_margin: 0.01   # rad inside the |θ| where f(θ) reaches the lead-screw end
    max_track_speed: 1.5           # m/s, thesis §3.1.1; both belts scaled, curvature kept
    max_track_acceleration: 3.0    # m/s², 0 = no limit
    initial_mode: tensioned        # tensioned | relaxed
    loop: thread                   # thread (absolute deadlines) | timer (rclpy timer)
    realtime_priority: 20          # SCHED_FIFO priority of the loop thread (0 = do not ask; refused -> normal)
    executor_priority: 10          # SCHED_FIFO priority of the subscription thread (holds the GIL briefly)
    diagnostics_period: 1.0        # s
    robot_description: ""          # '' = b2p2_description/config/b2p2.yaml
