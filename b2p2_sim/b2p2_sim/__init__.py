"""pybullet-backed simulated B2P2 speaking the real robot's serial protocols."""
