"""B2P2 control nodes: track-tension servo, drivers, teleoperation, stair climber, recorder."""

from b2p2_core.blas_threads import single_threaded_blas

# before any module of this package imports numpy (rclpy's messages do)
single_threaded_blas()
