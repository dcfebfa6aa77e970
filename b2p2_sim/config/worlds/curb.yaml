# A 0.20 m curb ("trottoir", thesis §3.1.2.1 a), 1 m ahead of the robot's rear axle.
name: curb
robot_start: {x: 0.3, y: 0.0, yaw: 0.0}
obstacles:
  - {type: curb, height: 0.20, x: 1.3, depth: 2.0, width: 2.0}
