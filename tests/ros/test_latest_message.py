"""LatestMessage over real DDS: the newest message of a topic, once, with its reception time."""

from __future__ import annotations

import pytest

from ros_harness import spinning_node, wait_for

pytest.importorskip("rclpy")


def test_take_gives_the_newest_message_once_with_its_reception_time():
    from sensor_msgs.msg import Imu

    from b2p2_control.latest_message import LatestMessage

    with spinning_node("latest_message_test") as (node, spin):
        ticks = iter(range(1, 1 << 30))
        latest = LatestMessage(node, Imu, "latest_test/imu", 10, lambda: float(next(ticks)))
        pub = node.create_publisher(Imu, "latest_test/imu", 10)
        wait_for(lambda: pub.get_subscription_count() > 0, 10.0, spin, "the subscription matched")
        assert latest.take() is None                      # nothing received yet
        for k in range(5):
            m = Imu()
            m.header.frame_id = f"sample {k}"
            m.orientation.w = float(k)
            pub.publish(m)
        wait_for(lambda: latest.received == 5, 10.0, spin, "five messages received")
        msg, received_at = latest.take()
        assert msg.header.frame_id == "sample 4" and msg.orientation.w == 4.0
        assert received_at == 5.0                        # the clock read when the newest came
        assert latest.take() is None                      # taken: not given twice
        m = Imu()
        m.header.frame_id = "sample 5"
        pub.publish(m)
        wait_for(lambda: latest.received == 6, 10.0, spin, "a sixth message")
        assert latest.take()[0].header.frame_id == "sample 5"
