# The half-cylinder "bumper" of §3.1.2.1 c (sheet metal). The thesis gives no size:
# chosen radius 0.15 m, axis across the path 1.2 m ahead of the rear axle.
name: bumper
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}   # nose 0.71 m ahead of axle 1
obstacles:
  - {type: bumper, x: 1.5, radius: 0.15, length: 1.5}
