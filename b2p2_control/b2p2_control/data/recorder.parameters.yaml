# recorder's parameters, the one source of their defaults: `recorder --list-parameters` prints them;
# the shipped config/recorder.yaml is checked against this file by the suite. The topic selection,
# splitting and compression are command-line options, as for `ros2 bag record`; --discovery-interval
# and --status-rate win over these two.
# name: default, description (units), range [lo, hi] of a number (none: any value).

discovery_interval:
  default: 0.25
  description: graph discovery period, s
  range: [0.01, 60.0]

status_rate:
  default: 1.0
  description: recorder/status rate, Hz
  range: [0.1, 100.0]
