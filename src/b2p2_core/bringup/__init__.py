"""Bringup of the whole system from one declarative system file (no ROS imports).

`system` parses the system YAML into processes (package, executable, parameter files,
arguments, remappings, the modes and hosts they belong to); `supervisor` starts them as
separate processes, the way `ros2 run` would, and stops them all cleanly.
"""
