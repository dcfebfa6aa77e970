"""Executables of b2p2_control: each module here with a main() is installed as `ros2 run b2p2_control <module>`."""
