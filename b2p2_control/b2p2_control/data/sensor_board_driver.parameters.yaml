# sensor_board_driver's parameters, the one source of their defaults: `sensor_board_driver --list-parameters` prints
# them; the shipped config/sensor_board_driver.yaml is checked against this file by the suite.
# name: default, description (units), range [lo, hi] of a number (none: any value).

port:
  default: /dev/b2p2_sensor_board
  description: serial device (or symlink) of the sensor board

baud_rate:
  default: 115200
  description: baud rate
  range: [1200, 4000000]

reconnect_period:
  default: 0.5
  description: s between attempts to open a missing device
  range: [0.05, 60.0]

frame_timeout:
  default: 0.5
  description: s without a valid frame before the link is reported down
  range: [0.02, 60.0]

max_buffer:
  default: 4096
  description: decoder buffer bound, bytes
  range: [128, 1048576]

status_rate:
  default: 1.0
  description: Hz of sensor_board/status and /diagnostics
  range: [0.1, 50.0]

front_models:
  default: [GP2D150A, GP2D120, GP2D12, GP2Y0A21YK0F]
  description: SHARP model of front_0..front_3

lateral_models:
  default: [GP2Y0A21YK0F, GP2Y0A21YK0F]
  description: SHARP model of lateral left, right

calibration_file:
  default: ''
  description: YAML with per-sensor calibration overrides (doc/drivers.md)

filter_window:
  default: 5
  description: median window of each IR sensor (1 = no filtering)
  range: [1, 31]

outlier_threshold:
  default: 0.05
  description: m, jump from the median counted as an outlier
  range: [0.001, 10.0]

chassis_offset:
  default: [1024.0, 1024.0]
  description: chassis inclinometer offsets x, y (counts)

chassis_sensitivity:
  default: [819.0, 819.0]
  description: chassis inclinometer counts per g, x, y

chassis_cross_axis:
  default: [1.0, 0.0, 0.0, 1.0]
  description: chassis cross-axis matrix, row-major

front_offset:
  default: 1024.0
  description: front inclinometer offset (counts)
  range: [-1000000.0, 1000000.0]

front_sensitivity:
  default: 819.0
  description: front inclinometer counts per g
  range: [-1000000.0, 1000000.0]

inclinometer_noise_counts:
  default: 1.5
  description: 1-sigma inclinometer noise (counts)
  range: [0.0, 1000.0]

yaw_variance:
  default: 1000000.0
  description: rad^2 reported for the unobservable yaw
  range: [0.0, 1000000000000.0]

distance_reference:
  default: nose
  description: ir/distance from the 'nose' or the 'sensor'

imu_rate:
  default: 25.0
  description: Hz of imu/chassis and imu/front (the newest frame's inclinations; 0 = every frame)
  range: [0.0, 1000.0]

default_elongation:
  default: 0.1
  description: m, l used until joint_states gives it
  range: [0.0, 1.0]

front_frame:
  default: ir_support_link
  description: frame of the four front IR sensors

lateral_left_frame:
  default: ir_lateral_left_link
  description: frame of the left lateral IR

lateral_right_frame:
  default: ir_lateral_right_link
  description: frame of the right lateral IR

chassis_imu_frame:
  default: chassis_imu_link
  description: frame of the chassis inclinometer

front_imu_frame:
  default: front_imu_link
  description: frame of the front inclinometer

servo_joint:
  default: ir_support_joint
  description: joint name of the IR support servo angle

realtime_priority:
  default: 15
  description: SCHED_FIFO priority of the reader thread, 0 = do not ask (falls back to the normal policy if refused)
  range: [0, 99]
