# The GA training stair of chapter 5 (mixed profile): 3 x (0.10 x 0.30), 3 x (0.20 x 0.30),
# 3 x (0.15 x 0.25).
name: thesis_training
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}   # nose 0.71 m ahead of axle 1
obstacles:
  - {type: stair, stair: thesis_training, x: 0.0}
