"""Executables of b2p2_planning: each module here with a main() is installed as `ros2 run b2p2_planning <module>`."""
