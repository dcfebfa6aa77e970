"""Constrained joint-space planner service for n-stage VGSTVs (interval analysis, box graph)."""
