"""Which ROS nodes run in a DDS domain, asked of DDS itself (for the bringup's domain claim)."""

from __future__ import annotations

import os
import time

import rclpy

PROBE_NODE = "_b2p2_domain_probe"  # a leading underscore: hidden from node lists

#: s the probe listens for a domain's nodes. Fast DDS announces a participant at its start and
#: then every 3 s: a probe that misses the answer to its own first announcements sees a running
#: node only at that node's next announcement. Measured here (a node already running, load 14 on
#: 2 cores): 16 probes saw it after 0.4-0.7 s (3 of them) or 2.1-3.3 s (13); a 1 s window missed it
#: in most of them. A free domain costs the whole window at the bringup's start.
PROBE_WINDOW = 4.0


def nodes_in_domain(domain_id: int, discovery_range: str, wait_s: float = PROBE_WINDOW,
                    looking_for: frozenset[str] = frozenset()) -> set[str]:
    """Names of the nodes discovered in ``domain_id`` within ``wait_s`` s (sooner once one of
    ``looking_for`` is seen), discovering with ``discovery_range`` as the run itself will."""
    saved = {k: os.environ.get(k) for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY")}
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery_range
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    ctx = rclpy.Context()
    try:
        rclpy.init(context=ctx, domain_id=domain_id)
        node = rclpy.create_node(PROBE_NODE, context=ctx, enable_rosout=False, start_parameter_services=False)
        seen: set[str] = set()
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline and not seen & looking_for:
            seen |= {name for name, _ns in node.get_node_names_and_namespaces()}
            time.sleep(0.05)  # discovery runs in DDS's own threads; this only polls its graph
        node.destroy_node()
        return seen - {PROBE_NODE}
    finally:
        rclpy.try_shutdown(context=ctx)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
