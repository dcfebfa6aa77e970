# Flat ground only (speed / turn-rate checks, teleoperation).
name: flat
robot_start: {x: 0.0, y: 0.0, yaw: 0.0}
obstacles: []
