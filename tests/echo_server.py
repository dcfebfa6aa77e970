"""A separate process for the interface round-trip test.

For every message type T of a package it subscribes roundtrip/in/T and republishes
what it receives on roundtrip/out/T; for every service type S it serves
roundtrip/srv/S, answering with a response filled from the request's content, so the
caller can check both directions. Usage: python echo_server.py b2p2_msgs
"""

from __future__ import annotations

import sys
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from msg_fill import fill, interface_classes, seed_of  # noqa: E402
from ros_harness import serve_until_stopped  # noqa: E402

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def main() -> int:
    package = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node("interface_echo_server")
    msgs, srvs = interface_classes(package)
    keep = []
    for cls in msgs:
        pub = node.create_publisher(cls, f"roundtrip/out/{cls.__name__}", QOS)
        keep.append(node.create_subscription(cls, f"roundtrip/in/{cls.__name__}", pub.publish, QOS))
        keep.append(pub)
    for srv in srvs:
        def answer(request, response, _srv=srv):
            return fill(_srv.Response, seed_of(request))
        keep.append(node.create_service(srv, f"roundtrip/srv/{srv.__name__}", answer))
    node.get_logger().info(f"echoing {len(msgs)} messages and {len(srvs)} services of {package}")
    serve_until_stopped(node, SingleThreadedExecutor())
    return 0


if __name__ == "__main__":
    sys.exit(main())
