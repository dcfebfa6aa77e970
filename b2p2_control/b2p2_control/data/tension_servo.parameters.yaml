# tension_servo's parameters, the one source of their defaults: `tension_servo --list-parameters` prints
# them; the shipped config/tension_servo.yaml is checked against this file by the suite.
# name: default, description (units), range [lo, hi] of a number (none: any value).

rate_hz:
  default: 100.0
  description: control-loop and actuators/command rate, Hz
  range: [1.0, 1000.0]

state_rate:
  default: 20.0
  description: front_part/state rate, Hz (at most rate_hz); a tick whose mode, holding, active limits or violation count changed is published at once
  range: [0.1, 1000.0]

theta_rate_max:
  default: 1.0
  description: front-part rate limit, rad/s (also the motor's velocity_limit)
  range: [0.01, 5.0]

elongation_rate_max:
  default: 0.05
  description: lead-screw rate limit, m/s
  range: [0.001, 0.5]

perimeter_margin:
  default: 0.0005
  description: margin kept inside [L_min, L_max], m (noise + model error)
  range: [0.0, 0.004]

feedback_latency:
  default: 0.03
  description: max age of joint feedback + command transport, s (reachable box)
  range: [0.0, 0.5]

joint_timeout:
  default: 0.2
  description: 'joint_states older than this: all motors hold, s'
  range: [0.01, 10.0]

command_timeout:
  default: 0.5
  description: 'front_part/command silent this long: front motors hold, s (0 = never)'
  range: [0.0, 600.0]

cmd_vel_timeout:
  default: 0.5
  description: 'cmd_vel silent this long: tracks hold, s (0 = never)'
  range: [0.0, 600.0]

tensioned_theta_margin:
  default: 0.01
  description: tensioned |θ| kept this far inside the f(θ) ≤ l_max limit, rad
  range: [0.0, 0.5]

max_track_speed:
  default: 1.5
  description: belt speed saturation, m/s (curvature kept)
  range: [0.01, 5.0]

max_track_acceleration:
  default: 3.0
  description: belt acceleration limit, m/s² (0 = none)
  range: [0.0, 100.0]

initial_mode:
  default: tensioned
  description: 'mode at start: tensioned | relaxed'

loop:
  default: thread
  description: 'loop implementation: thread (absolute deadlines) | timer (rclpy timer)'

realtime_priority:
  default: 20
  description: SCHED_FIFO priority of the loop thread, 0 = do not ask (falls back if refused)
  range: [0, 99]

executor_priority:
  default: 10
  description: SCHED_FIFO priority of the executor (subscriptions) thread, 0 = do not ask; keeps the GIL holder from being preempted by other processes
  range: [0, 99]

diagnostics_period:
  default: 1.0
  description: period of /diagnostics, s
  range: [0.05, 60.0]

robot_description:
  default: ''
  description: robot YAML path ('' = b2p2_description/config/b2p2.yaml)
