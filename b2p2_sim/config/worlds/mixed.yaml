# A mixed profile: a landing between two flights of different steps, then a curb.
name: mixed
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}   # nose 0.71 m ahead of axle 1
obstacles:
  - type: stair
    x: 0.0
    stair:
      approach: 1.0
      top: 1.0
      width: 1.5
      steps:
        - {rise: 0.15, run: 0.28}
        - {rise: 0.15, run: 0.28}
        - {rise: 0.15, run: 0.28, landing: 0.8}
        - {rise: 0.20, run: 0.25}
        - {rise: 0.20, run: 0.25}
