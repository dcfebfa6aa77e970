# stair_climber's parameters, the one source of their defaults: `stair_climber --list-parameters` prints
# them; the shipped config/stair_climber.yaml is checked against this file by the suite.
# name: default, description (units), range [lo, hi] of a number (none: any value).

rate_hz:
  default: 20.0
  description: 'fixed command rate, Hz (the simulator trained at 20 Hz: 1 cm steps at 0.2 m/s)'
  range: [1.0, 200.0]

forward_speed:
  default: 0.2
  description: m/s forward while engaged (training speed)
  range: [0.0, 1.5]

sensor_timeout:
  default: 0.5
  description: 's: an input older than this disengages'
  range: [0.05, 10.0]

invalid_timeout:
  default: 1.0
  description: s of continuously invalid (NaN) ir/distance that disengages
  range: [0.0, 10.0]

max_inclination_deg:
  default: 65.0
  description: 'deg: |chassis inclination| beyond this (tip-over margin) disengages'
  range: [5.0, 89.0]

ir_max:
  default: 0.8
  description: 'm: ranges beyond (or +inf) mean nothing ahead'
  range: [0.1, 5.0]

distance_reference:
  default: nose
  description: 'what ir/distance measures: ''nose'' (the driver''s default) or ''sensor'''

weights_file:
  default: ''
  description: weights artifact YAML; empty = the shipped climber_weights.yaml

policy:
  default: network
  description: the front part's posture policy, 'network' (the weights artifact) or 'hand' (the hand-written sanity policy, for comparisons)

descent_weights_file:
  default: ''
  description: descent network weights artifact YAML; empty = the shipped descent_weights.yaml

descent_policy:
  default: network
  description: the front part's posture going down, 'network' (the descent weights artifact) or 'hand' (30 deg below the chassis line, the sanity policy)

posture_after_top:
  default: flat
  description: "named posture (postures_file) the front part is moved to at the top (and at the bottom of a descent), through the planner in relaxed mode; '' = stay"

postures_file:
  default: ''
  description: the named postures' YAML ('' = the shipped b2p2_control/config/postures.yaml)

done_distance:
  default: 0.5
  description: m of net forward odometry level with nothing ahead, after the last step was seen from the stair (nothing ahead while pitched), before DONE
  range: [0.05, 5.0]

descent_speed:
  default: 0.15
  description: m/s forward while engaged to descend (facing down the stair)
  range: [0.0, 1.5]

descent_edge_distance:
  default: 3.0
  description: m of odometry engaged to descend without ever going nose-down (no top edge found) before a FAULT
  range: [0.1, 50.0]

descent_done_distance:
  default: 1.0
  description: m of net forward odometry level after going down before DONE at the bottom (longer than an intermediate landing's level stretch)
  range: [0.05, 5.0]

turn_rate:
  default: 0.5
  description: rad/s of chassis yaw rate turning around in place (stair_climber/turn_around)
  range: [0.05, 2.0]

turn_odometry_ratio:
  default: 0.91
  description: 'chassis yaw / track-odometry yaw turning in place (skid steering slips; pybullet, front part in line: 158 deg of yaw for 174 deg of odometry)'
  range: [0.3, 1.2]

turn_max_tilt_deg:
  default: 12.0
  description: deg of |inclination| or |roll| that stops a turn in place (a track over the landing's edge)
  range: [1.0, 45.0]

done_inclination_deg:
  default: 3.0
  description: 'deg: |chassis inclination| below this is level (DONE needs it over done_distance)'
  range: [0.5, 10.0]

min_climb_height:
  default: 0.05
  description: 'm: height estimate since engagement (odometry x sin inclination, summed) needed for DONE; half the thesis''s smallest step (0.10 m)'
  range: [0.0, 2.0]

top_timeout:
  default: 10.0
  description: 's level again after climbing without the top confirmed: FAULT, tracks stopped'
  range: [1.0, 300.0]

stall_time:
  default: 6.0
  description: 's pitched with the inclination inside +-stall_band_deg and the distance inside +-stall_distance: jammed (tracks slipping), disengages; 0 = off'
  range: [0.0, 120.0]

stall_band_deg:
  default: 2.0
  description: 'deg: inclination band of the stall detection'
  range: [0.1, 20.0]

stall_distance:
  default: 0.05
  description: 'm: distance band of the stall detection'
  range: [0.005, 1.0]

heading_psi_gain:
  default: 0.5
  description: '(rad/s)/rad: cmd_vel angular.z per rad of yaw to the stairwell''s walls, estimated from the lateral range finders and the track odometry (thesis 5.7); 0 = off'
  range: [0.0, 10.0]

heading_offset_gain:
  default: 0.5
  description: '(rad/s)/m: angular.z per m of lateral offset from the middle of the walls (from where the climb started while only one wall is seen); 0 = off'
  range: [0.0, 10.0]

heading_roll_gain:
  default: 2.0
  description: '(rad/s)/rad: angular.z per rad of chassis roll (skewed on nosings the robot rolls, about -0.6 rad of roll per rad of yaw); 0 = off'
  range: [0.0, 10.0]

max_turn_rate:
  default: 0.4
  description: 'rad/s: limit of the heading correction'
  range: [0.0, 2.0]
