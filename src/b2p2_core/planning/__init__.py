"""Constrained joint-space planner for n-stage VGSTVs (thesis chapter 4), ROS-free.

- :mod:`.model`: the robot (q = [B, q1..q2n], wheel positions 4.23, convex hull);
- :mod:`.envelopes`: envelope enumeration (4.15, Algorithm 1) and characterisation (4.16-4.26);
- :mod:`.interval`: vectorised interval arithmetic with outward rounding;
- :mod:`.inclusion`: inclusion functions and box classification (SIVIA over all envelopes);
- :mod:`.paving`: the paving (Algorithm 2; per-envelope CSPs, Algorithm 3), its face graph, the cache;
- :mod:`.graph`: components, point location, Dijkstra / A*, guaranteed routes (Fig. 4.22);
- :mod:`.certify`: certified straight segments (start/goal connection, smoothing);
- :mod:`.planner`: the query facade with the service's error codes;
- :mod:`.checker`: the independent high-precision path checker (mpmath);
- :mod:`.configs`: named robot configurations (robots.yaml, B2P2 from its description).
"""

from .envelopes import enumerate_envelopes, envelope_count, envelope_name
from .model import VgstvConfig
from .paving import Paving, cached_pave, pave
from .planner import PlanError, Planner, PlanResult

__all__ = ["VgstvConfig", "Paving", "pave", "cached_pave", "Planner", "PlanError", "PlanResult",
           "enumerate_envelopes", "envelope_count", "envelope_name"]
