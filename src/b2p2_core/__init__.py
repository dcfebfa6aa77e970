"""B2P2 core library: the robot's models and algorithms, free of any ROS dependency.

Everything here is plain Python + numpy/scipy and can be imported, tested and
benchmarked without a ROS installation. The ROS 2 packages (b2p2_control,
b2p2_planning, b2p2_sim) are thin shells around it.
"""

__version__ = "0.1.0"
