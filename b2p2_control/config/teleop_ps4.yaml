# teleop mapping for a DualShock 4 (Linux hid-playstation driver, kernel >= 5.12, joystick
# API as read by joy_driver / joy_linux). Axes: 0 left X (left +1), 1 left Y (up +1), 2 L2
# (rest +1, pressed -1), 3 right X, 4 right Y, 5 R2, 6 d-pad X, 7 d-pad Y. Buttons:
# 0 Cross, 1 Circle, 2 Triangle, 3 Square, 4 L1, 5 R1, 6 L2, 7 R2, 8 Share, 9 Options,
# 10 PS, 11 L3, 12 R3.
teleop:
  ros__parameters:
    require_enable_button: true
    enable_button: 4            # L1: deadman
    enable_turbo_button: 5      # R1: turbo
    axis_linear:
      x: 1
    scale_linear:
      x: 0.5
    scale_linear_turbo:
      x: 1.5
    axis_angular:
      yaw: 0
    scale_angular:
      yaw: 1.0
    scale_angular_turbo:
      yaw: 2.5
    inverted_reverse: false
    front_command: rate
    axis_front: 4               # right stick up/down -> theta rate
    scale_front: 0.8
    axis_elongation: 3          # right stick left/right -> l rate (relaxed only)
    scale_elongation: -0.04
    axis_deadband: 0.1
    mode_toggle_button: 2       # Triangle: tensioned <-> relaxed
    engage_button: 9            # Options: engage the stair climber (to climb)
    descend_button: 10          # PS: engage it to descend (on a top landing, facing down)
    disengage_button: 3         # Square: disengage
    estop_button: 1             # Circle: emergency stop
    estop_release_button: 0     # Cross (with L1 held): release
    joy_timeout: 0.5
    climber_requires_enable: true
    # named postures (config/postures.yaml), L1 held, through the planner: R3: flat, L3: stair approach, Share: stowed
    postures: [flat, stair_approach, stowed]
    posture_buttons: [12, 11, 8]
