# Commands for B2P2's four motors, sent at a fixed rate (topic /actuators/command).
# Consumers: the motor-board driver (AT commands over RS232) or the simulator.

std_msgs/Header header       # stamp: when computed
MotorCommand[] motors        # any subset of the four motors; absent ones keep their command
