# The stair of the ZMP experiment (§3.3.3): 0.15 m rise x 0.28 m run.
name: thesis_zmp
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}   # nose 0.71 m ahead of axle 1
obstacles:
  - {type: stair, stair: thesis_zmp, x: 0.0}
