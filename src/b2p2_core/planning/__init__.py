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
- :mod:`.configs`: named robot configurations (robots.yaml, B2P2 from its description);
- :mod:`.execution`: a planned path's set-point at any time (what a follower streams).

Import the modules themselves (``from b2p2_core.planning.planner import Planner``): the package
loads none of them, so a node that only follows a path does not load the planner (scipy).
"""
