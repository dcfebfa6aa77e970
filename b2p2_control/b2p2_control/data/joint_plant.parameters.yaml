# joint_plant's parameters, the one source of their defaults: `joint_plant --list-parameters` prints
# them; the shipped config/joint_plant.yaml is checked against this file by the suite.
# name: default, description (units), range [lo, hi] of a number (none: any value).

rate_hz:
  default: 200.0
  description: integration rate, Hz
  range: [1.0, 2000.0]

publish_rate_hz:
  default: 100.0
  description: joint_states rate, Hz
  range: [1.0, 1000.0]

tau_tracks:
  default: 0.05
  description: track motors' velocity time constant, s
  range: [0.0, 5.0]

tau_front:
  default: 0.02
  description: front-part position loop time constant, s
  range: [0.0, 5.0]

tau_elongation:
  default: 0.02
  description: lead-screw position loop time constant, s
  range: [0.0, 5.0]

initial_theta:
  default: 0.0
  description: θ at start, rad
  range: [-3.0, 3.0]

initial_elongation:
  default: -1.0
  description: 'l at start, m (< 0: f(initial_theta), the tensioned posture)'
  range: [-1.0, 1.0]

command_timeout:
  default: 0.5
  description: hold all motors when actuators/command is silent this long, s (0 = never)
  range: [0.0, 600.0]

diagnostics_period:
  default: 1.0
  description: period of /diagnostics, s
  range: [0.05, 60.0]
