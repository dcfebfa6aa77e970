# teleop mapping for an Xbox 360 / Xbox One pad (Linux xpad driver, joystick API as read by
# joy_driver / joy_linux). Axes: 0 left X (left +1), 1 left Y (up +1), 2 LT (rest +1,
# pressed -1), 3 right X, 4 right Y, 5 RT, 6 d-pad X, 7 d-pad Y. Buttons: 0 A, 1 B, 2 X,
# 3 Y, 4 LB, 5 RB, 6 Back, 7 Start, 8 Guide, 9 L3, 10 R3.
teleop:
  ros__parameters:
    require_enable_button: true
    enable_button: 4            # LB: deadman, hold to move
    enable_turbo_button: 5      # RB: move with the turbo scales
    axis_linear:
      x: 1                      # left stick up/down -> forward speed
    scale_linear:
      x: 0.5                    # m/s
    scale_linear_turbo:
      x: 1.5                    # m/s (thesis maximum)
    axis_angular:
      yaw: 0                    # left stick left/right -> turn rate
    scale_angular:
      yaw: 1.0                  # rad/s
    scale_angular_turbo:
      yaw: 2.5
    inverted_reverse: false
    front_command: rate         # right stick up/down -> theta rate
    axis_front: 4
    scale_front: 0.8            # rad/s at full deflection
    axis_elongation: 3          # right stick left/right -> l rate (relaxed mode only)
    scale_elongation: -0.04     # m/s; stick right (-1) lengthens
    axis_deadband: 0.1
    mode_toggle_button: 3       # Y: tensioned <-> relaxed
    engage_button: 7            # Start: engage the stair climber (to climb)
    descend_button: 8           # Guide: engage it to descend (on a top landing, facing down)
    disengage_button: 2         # X: disengage it (releasing LB also does)
    estop_button: 1             # B: emergency stop
    estop_release_button: 0     # A (with LB held): release the emergency stop
    joy_timeout: 0.5
    climber_requires_enable: true
    # named postures (config/postures.yaml), LB held, through the planner: R3: flat, L3: stair approach, Back: stowed
    postures: [flat, stair_approach, stowed]
    posture_buttons: [10, 9, 6]
