"""Constrained joint-space planner service for n-stage VGSTVs (interval analysis, box graph)."""

from b2p2_core.blas_threads import single_threaded_blas

# before any module of this package imports numpy (rclpy's messages do)
single_threaded_blas()
