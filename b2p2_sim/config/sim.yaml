# Parameters of the simulator node (b2p2_sim/nodes/sim.py), ROS 2 parameter-file format:
#   ./b2p2 run b2p2_sim sim --ros-args --params-file b2p2_sim/config/sim.yaml
# The physics model itself is in physics.yaml; worlds in worlds/*.yaml.
/**:
  ros__parameters:
    world: thesis_real            # name in worlds/, a YAML path, or a stair spec (10x0.20x0.25)
    physics_config: ""            # "" = the installed physics.yaml
    mass_model: ""                # "" = physics.yaml's default (calibrated); "thesis" = B.3 as is
    real_time_factor: 1.0         # 0 = as fast as possible
    gui: false
    direct_io: false              # true: actuators/command in, joint_states out (no motor_driver)
    serial_devices: true          # ptys for sensor_board_driver and motor_driver
    run_dir: /tmp/b2p2_sim        # symlinks sensor_board, motor_<joint> and devices.yaml
    ground_truth_rate: 50.0       # Hz of sim/ground_truth (simulated time)
    joint_states_rate: 100.0      # Hz of joint_states with direct_io
    command_timeout: 0.5          # s (simulated) without actuators/command -> tracks stop (direct_io)
    initial_theta: 0.0            # rad
    sensor_noise: true
    seed: 0
    max_sim_time: 0.0             # s; 0 = run until stopped
    diagnostics_period: 1.0       # s (wall clock) between /diagnostics messages
    clock_rate: 100.0             # Hz (simulated) of /clock: the finest control period of the stack
    lockstep: false               # true: hold simulated time while a participant lags (system.yaml sets it)
    lockstep_topics: ["actuators/command", "stair_climber/state"]   # header stamps = progress
    lockstep_topic_lags: [0.04, 0.09]   # s (simulated) each may lag: period + clock period + 2 steps
    lockstep_device_lag: 0.04     # s (simulated) a serial driver may lag (its 10 ms cycle)
    lockstep_timeout: 5.0         # s (wall) without progress: the participant is lost (killed, hung)
