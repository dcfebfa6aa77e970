# The stair B2P2 climbed autonomously (thesis chapter 5): 10 steps 0.20 m rise x 0.25 m run,
# indoors between two walls (the lateral range finders keep the heading on them, §5.7).
# The default world of the simulator.
name: thesis_real
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}   # nose 0.71 m ahead of axle 1
obstacles:
  - {type: stair, stair: thesis_real, x: 0.0, walls: true}
