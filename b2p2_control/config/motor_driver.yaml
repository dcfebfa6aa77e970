# motor_driver: four AT-command motor boards, one RS232 port each (doc/serial_protocols.md).
motor_driver:
  ros__parameters:
    joint_names: [left_track_joint, right_track_joint, front_joint, elongation_joint]
    ports: [/dev/b2p2_motor_left, /dev/b2p2_motor_right, /dev/b2p2_motor_front, /dev/b2p2_motor_elongation]
    counts_per_unit: [265258.23848649225, 265258.23848649225, 63661.97723675814, 1000000.0]
    baud_rate: 115200
    rate: 100.0
    reply_timeout: 0.05
    retries: 2
    board_watchdog_ms: 250
    command_timeout: 0.3
    status_rate: 10.0             # Hz of motors/status
    diagnostics_period: 1.0       # s between two /diagnostics
    feedback_timeout: 0.2
    reconnect_period: 0.5
    check_identity: true
    lost_after: 2                 # missed cycles (each after its retries) before a board is reported lost
