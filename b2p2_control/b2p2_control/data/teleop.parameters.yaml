# teleop's parameters, the one source of their defaults: `teleop --list-parameters` prints them;
# b2p2_core.teleop.TeleopConfig and the shipped config/teleop_*.yaml are checked against this file
# by the suite. teleop_twist_joy's names (axis_linear.x, ...) where it has the parameter.
# name: default, description (units), range [lo, hi] of a number (none: any value).

require_enable_button:
  default: true
  description: motion only while the enable (deadman) button is held

enable_button:
  default: 0
  description: deadman button index
  range: [-1, 63]

enable_turbo_button:
  default: -1
  description: turbo (and enable) button index, -1 none
  range: [-1, 63]

axis_linear.x:
  default: 1
  description: axis index of the forward speed
  range: [-1, 63]

scale_linear.x:
  default: 0.5
  description: m/s forward at full deflection
  range: [-100.0, 100.0]

scale_linear_turbo.x:
  default: 1.0
  description: m/s forward at full deflection, turbo
  range: [-100.0, 100.0]

axis_angular.yaw:
  default: 0
  description: axis index of the turn rate
  range: [-1, 63]

scale_angular.yaw:
  default: 1.0
  description: 'rad/s of turn (REP 103: left > 0) at full deflection'
  range: [-100.0, 100.0]

scale_angular_turbo.yaw:
  default: 2.0
  description: rad/s of turn at full deflection, turbo
  range: [-100.0, 100.0]

inverted_reverse:
  default: false
  description: reversing inverts the turn (as a car steers)

front_command:
  default: rate
  description: '''rate'' (axis -> rad/s of the front part) or ''position'' (axis -> rad)'

axis_front:
  default: 4
  description: axis index of the front-part command
  range: [-1, 63]

scale_front:
  default: 0.5
  description: rad/s (rate) or rad (position) of the front part at full deflection
  range: [-100.0, 100.0]

front_offset:
  default: 0.0
  description: 'rad: front-part angle at rest, position mode'
  range: [-100.0, 100.0]

axis_elongation:
  default: 3
  description: axis index of the lead-screw command (relaxed mode only)
  range: [-1, 63]

scale_elongation:
  default: 0.03
  description: m/s of the lead screw at full deflection (relaxed mode only)
  range: [-1.0, 1.0]

elongation_lower:
  default: 0.0
  description: 'm: lower end of the integrated elongation command'
  range: [0.0, 1.0]

elongation_upper:
  default: 0.2
  description: 'm: upper end of the integrated elongation command'
  range: [0.0, 1.0]

axis_deadband:
  default: 0.0
  description: extra |axis| below which the front-part and lead-screw axes read 0
  range: [0.0, 0.99]

mode_toggle_button:
  default: 3
  description: 'button index: tensioned <-> relaxed'
  range: [-1, 63]

engage_button:
  default: 2
  description: 'button index: engage the stair climber'
  range: [-1, 63]

descend_button:
  default: -1
  description: 'button index: engage the stair climber to descend (the robot on a top landing facing down the stair); -1 = none'
  range: [-1, 63]

disengage_button:
  default: 1
  description: 'button index: disengage the stair climber'
  range: [-1, 63]

estop_button:
  default: 6
  description: 'button index: emergency stop on'
  range: [-1, 63]

estop_release_button:
  default: 7
  description: 'button index: emergency stop off (hold enable)'
  range: [-1, 63]

joy_timeout:
  default: 0.5
  description: s without Joy -> one zero command
  range: [0.01, 60.0]

max_linear:
  default: 1.5
  description: 'm/s: clamp of the forward speed (the thesis''s maximum speed)'
  range: [0.0, 10.0]

max_angular:
  default: 9.7
  description: 'rad/s: clamp of the turn rate (2 x 1.5 m/s / 0.31 m track gauge)'
  range: [0.0, 50.0]

climber_requires_enable:
  default: true
  description: releasing enable while the climber is engaged disengages it

estop_on_joy_loss:
  default: false
  description: a lost joystick also engages the emergency stop

postures:
  default: [flat, stair_approach, stowed]
  description: named postures (postures_file) reachable by button, through the planner in relaxed mode

posture_buttons:
  default: [-1, -1, -1]
  description: button index of each of postures (-1 none); hold enable, released or a front-part axis moved stops it

publish_stamped_twist:
  default: false
  description: publish TwistStamped instead of Twist

frame:
  default: base_link
  description: frame_id of TwistStamped

postures_file:
  default: ''
  description: the named postures' YAML ('' = the shipped b2p2_control/config/postures.yaml)

check_rate:
  default: 50.0
  description: Hz of the Joy-timeout check
  range: [1.0, 1000.0]
