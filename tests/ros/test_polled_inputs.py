"""Polled input topics over real DDS: taken at the node's rate, never by its executor."""

from __future__ import annotations

import time

import pytest
from ros_harness import spinning_node, wait_for

pytest.importorskip("rclpy")


def _publish(pub, labels: list[str]) -> None:
    from sensor_msgs.msg import Imu

    for k, label in enumerate(labels):
        m = Imu()
        m.header.frame_id = label
        m.orientation.w = float(k)
        pub.publish(m)


def test_take_newest_gives_the_newest_message_once_stamped_when_taken():
    from sensor_msgs.msg import Imu

    from b2p2_control.polled_inputs import PolledInputs

    with spinning_node("polled_newest_test") as (node, spin):
        inputs = PolledInputs(node)
        try:
            ticks = iter(range(1, 1 << 30))
            topic = inputs.topic(Imu, "polled_test/imu", 10, lambda: float(next(ticks)))
            pub = node.create_publisher(Imu, "polled_test/imu", 10)
            wait_for(lambda: pub.get_subscription_count() > 0, 10.0, spin, "the subscription matched")
            assert topic.take_newest() is None                 # nothing came yet
            _publish(pub, [f"sample {k}" for k in range(5)])
            # the node's executor spins meanwhile and must not consume them
            end = time.monotonic() + 0.3
            while time.monotonic() < end:
                spin(0.02)
            got = None
            deadline = time.monotonic() + 10.0
            while topic.received < 5 and time.monotonic() < deadline:
                got = topic.take_newest() or got
                spin(0.01)
            assert topic.received == 5, "every message reached the polled subscription"
            msg, taken_at = got
            assert msg.header.frame_id == "sample 4" and msg.orientation.w == 4.0
            assert taken_at >= 1.0                             # the clock read at the take
            assert topic.take_newest() is None                 # taken: not given twice
        finally:
            inputs.destroy()


def test_take_all_gives_every_message_in_order_and_the_owner_remaps():
    import rclpy
    from sensor_msgs.msg import Imu

    from b2p2_control.polled_inputs import PolledInputs

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        owner = rclpy.create_node("polled_all_test", context=ctx,
                                  cli_args=["--ros-args", "-r", "polled_in:=polled_test/remapped"])
        inputs = PolledInputs(owner)
        try:
            assert inputs.node.get_name() == "_polled_all_test_inputs"
            topic = inputs.topic(Imu, "polled_in", 10, lambda: 7.0)
            assert topic.subscription.topic_name == "/polled_test/remapped"
            pub = owner.create_publisher(Imu, "/polled_test/remapped", 10)
            wait_for(lambda: pub.get_subscription_count() > 0, 10.0, None, "the subscription matched")
            labels = [f"m{k}" for k in range(6)]
            _publish(pub, labels)
            seen: list[str] = []
            deadline = time.monotonic() + 10.0
            while len(seen) < len(labels) and time.monotonic() < deadline:
                got = topic.take_all()
                assert all(t == 7.0 for _, t in got)
                seen += [m.header.frame_id for m, _ in got]
                time.sleep(0.01)  # polling period of this reader (not synchronisation: the loop waits on `seen`)
            assert seen == labels
        finally:
            inputs.destroy()
            owner.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
