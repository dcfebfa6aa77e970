# stair_climber parameters (b2p2_control/doc/stair_climbing.md).
stair_climber:
  ros__parameters:
    rate_hz: 20.0              # Hz, fixed rate of front_part/command and cmd_vel (training: 20 Hz)
    forward_speed: 0.20        # m/s while engaged (training speed)
    sensor_timeout: 0.5        # s: an input older than this disengages
    invalid_timeout: 1.0       # s of NaN ir/distance that disengages
    max_inclination_deg: 65.0  # deg: tip-over margin on |chassis inclination|
    ir_max: 0.80               # m: beyond (or +inf): nothing ahead
    distance_reference: nose   # ir/distance from the nose (sensor_board_driver default) or 'sensor'
    weights_file: ""           # empty: the shipped config/climber_weights.yaml
    policy: network            # posture policy: network (the weights) or hand (the sanity policy, for comparisons)
    descent_weights_file: ""   # empty: the shipped config/descent_weights.yaml
    descent_policy: network    # posture going down: network (the descent weights) or hand (30 deg below the chassis line)
    posture_after_top: flat    # at the top (and the bottom of a descent): the front part to this posture (config/postures.yaml) along a planned path; "" = stay
    postures_file: ""          # empty: the shipped config/postures.yaml
    done_distance: 0.50        # m of odometry level with nothing ahead, after the last step was seen, before DONE
    descent_speed: 0.15        # m/s while engaged to descend
    descent_done_distance: 1.0 # m of odometry level after going down before DONE at the bottom
    descent_edge_distance: 3.0 # m of odometry engaged to descend without finding the top edge: FAULT
    turn_rate: 0.5             # rad/s turning around in place on a landing (stair_climber/turn_around)
    turn_odometry_ratio: 0.91  # chassis yaw / track-odometry yaw in place (skid steering; pybullet measurement)
    turn_max_tilt_deg: 12.0    # deg of inclination or roll that stops a turn
    done_inclination_deg: 3.0  # deg: |inclination| below this is level
    min_climb_height: 0.05     # m: height estimate (odometry x sin inclination) needed for DONE
    top_timeout: 10.0          # s level after climbing without the top confirmed: FAULT, tracks stopped
    stall_time: 6.0            # s pitched, inclination and distance inside their bands: jammed, disengage; 0 = off
    stall_band_deg: 2.0        # deg
    stall_distance: 0.05       # m
    heading_psi_gain: 0.5      # (rad/s)/rad of yaw to the walls (lateral range finders + odometry)
    heading_offset_gain: 0.5   # (rad/s)/m of lateral offset from the middle of the walls
    heading_roll_gain: 2.0     # (rad/s)/rad of chassis roll (skewed on the nosings the robot rolls)
    max_turn_rate: 0.4         # rad/s: limit of the heading correction
