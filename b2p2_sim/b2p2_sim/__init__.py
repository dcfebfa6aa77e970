"""pybullet-backed simulated B2P2 speaking the real robot's serial protocols."""

from b2p2_core.blas_threads import single_threaded_blas

# before any module of this package imports numpy (rclpy's messages do)
single_threaded_blas()
