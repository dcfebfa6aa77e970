# sensor_board_driver: serial sensor board (doc/serial_protocols.md, doc/drivers.md).
sensor_board_driver:
  ros__parameters:
    port: /dev/b2p2_sensor_board      # udev symlink on the robot; the simulator's pty link in sim
    baud_rate: 115200
    reconnect_period: 0.5
    frame_timeout: 0.5
    status_rate: 1.0
    imu_rate: 25.0                    # Hz of imu/chassis, imu/front: the newest frame's (0 = every frame)
    front_models: [GP2D150A, GP2D120, GP2D12, GP2Y0A21YK0F]   # front_0..front_3, short to long range
    lateral_models: [GP2Y0A21YK0F, GP2Y0A21YK0F]
    calibration_file: ""              # YAML of per-sensor overrides, see doc/drivers.md
    filter_window: 5                  # median over 5 IR samples (~200 ms at the SHARP's 25 Hz)
    outlier_threshold: 0.05
    chassis_offset: [1024.0, 1024.0]
    chassis_sensitivity: [819.0, 819.0]
    chassis_cross_axis: [1.0, 0.0, 0.0, 1.0]
    front_offset: 1024.0
    front_sensitivity: 819.0
    inclinometer_noise_counts: 1.5
    yaw_variance: 1.0e+6
    distance_reference: nose
    default_elongation: 0.10
