"""Autonomous stair climbing (thesis chapter 5): quasi-static simulator, network, training."""
