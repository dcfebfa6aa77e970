"""Every b2p2_msgs message and service type round-trips between two processes over DDS."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
from msg_fill import fill, interface_classes, seed_of  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_harness import spinning_node, wait_for  # noqa: E402

HERE = Path(__file__).resolve().parent
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def test_every_interface_round_trips(processes):
    msgs, srvs = interface_classes("b2p2_msgs")
    assert len(msgs) >= 10 and len(srvs) >= 2, "b2p2_msgs lost interfaces"
    server = processes.start([sys.executable, str(HERE / "echo_server.py"), "b2p2_msgs"], name="echo")
    with spinning_node("interface_roundtrip_client") as (node, spin):
        received: dict[str, list] = {c.__name__: [] for c in msgs}
        pubs = {}
        for cls in msgs:
            node.create_subscription(cls, f"roundtrip/out/{cls.__name__}",
                                     lambda m, n=cls.__name__: received[n].append(m), QOS)
            pubs[cls.__name__] = node.create_publisher(cls, f"roundtrip/in/{cls.__name__}", QOS)
        # Wait until the server's subscription and publisher are matched for every type.
        wait_for(lambda: all(p.get_subscription_count() > 0 for p in pubs.values())
                 and all(node.count_publishers(f"roundtrip/out/{n}") > 0 for n in pubs),
                 timeout=30, spin=spin, what="echo server discovery")
        assert server.alive(), server.output()
        sent = {cls.__name__: fill(cls, 1000 + i) for i, cls in enumerate(msgs)}

        def all_echoed() -> bool:
            # Re-send (the same content) what has not come back yet: our wait does not prove that
            # the server's echo publisher has matched our subscription (a volatile writer drops
            # what it publishes before), nor that its reader has matched our writer.
            missing = [n for n in sent if not received[n]]
            for n in missing:
                pubs[n].publish(sent[n])
            return not missing

        wait_for(all_echoed, timeout=30, spin=spin,
                 what="all echoed messages", context=lambda: "missing " + ", ".join(n for n in sent if not received[n]))
        for name, msg in sent.items():
            assert received[name][0] == msg, f"{name} changed in transit"

        for i, srv in enumerate(srvs):
            client = node.create_client(srv, f"roundtrip/srv/{srv.__name__}")
            wait_for(client.service_is_ready, timeout=30, spin=spin, what=f"service {srv.__name__}")
            request = fill(srv.Request, 2000 + i)
            future = client.call_async(request)
            wait_for(future.done, timeout=30, spin=spin, what=f"{srv.__name__} response")
            assert future.result() == fill(srv.Response, seed_of(request)), f"{srv.__name__} round trip"
