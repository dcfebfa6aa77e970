# climb_mission's parameters, the one source of their defaults: `climb_mission --list-parameters` prints
# them; the shipped config/climb_mission.yaml is checked against this file by the suite.
# name: default, description (units), range [lo, hi] of a number (none: any value).

steps:
  default: 10
  description: 'number of steps of the stair (0: rely on the climber''s DONE state)'
  range: [0, 1000]

direction:
  default: up
  description: 'the mission: climb the stair (up), go down it from its top landing (down), or both (up_and_down: climb, turn around in place on the top landing, descend); the ground truth judges the steps climbed and descended'

timeout:
  default: 240.0
  description: s (simulated, ground-truth stamps) allowed from engagement to the top
  range: [1.0, 36000.0]

startup_timeout:
  default: 120.0
  description: s (wall time) allowed for the graph to come up
  range: [1.0, 3600.0]

settle:
  default: 2.0
  description: s (simulated, ground-truth stamps) to wait after the graph is up, before engaging
  range: [0.0, 60.0]

fault_watch:
  default: 3.0
  description: 's (simulated) the robot is watched after a climber fault: does it stay up?'
  range: [0.0, 60.0]

result_file:
  default: ''
  description: 'JSON file the verdict is written to (empty: none)'
