# A 0.20 m curb ("trottoir", thesis §3.1.2.1 a), 1 m ahead of the rear axle (0.29 m ahead of the nose).
name: curb
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}   # nose 0.71 m ahead of axle 1
obstacles:
  - {type: curb, height: 0.20, x: 1.0, depth: 2.0, width: 2.0}
