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


def test_polled_sim_clock_sets_the_node_clock_from_taken_clock_messages_only():
    """With use_sim_time the node's clock follows /clock as taken by update(), and the
    executor no longer gets a callback per /clock message; without it nothing changes."""
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.time_source import TimeSource
    from rosgraph_msgs.msg import Clock

    from b2p2_control.polled_clock import PolledSimClock
    from b2p2_control.polled_inputs import PolledInputs

    def time_source_subs(n) -> int:
        return sum(isinstance(getattr(s.callback, "__self__", None), TimeSource) for s in n.subscriptions)

    with spinning_node("polled_clock_test") as (node, spin):
        sim = rclpy.create_node("polled_clock_sim", context=node.context,
                                parameter_overrides=[Parameter("use_sim_time", value=True)])
        inputs = PolledInputs(sim)
        try:
            assert time_source_subs(sim) == 1                  # rclpy's own /clock subscription
            clock = PolledSimClock(sim, inputs)
            assert clock.active and time_source_subs(sim) == 0
            assert sim.get_clock().ros_time_is_active
            pub = node.create_publisher(Clock, "/clock", 10)
            wait_for(lambda: pub.get_subscription_count() > 0, 10.0, spin, "the polled /clock matched")
            for sec in (5, 7):
                msg = Clock()
                msg.clock.sec = sec
                pub.publish(msg)
                spin(0.0)
                assert sim.get_clock().now().nanoseconds < sec * 10**9  # not before it is taken
                wait_for(clock.update, 10.0, spin, f"/clock {sec} taken")
                assert sim.get_clock().now().nanoseconds == sec * 10**9
            assert clock.updates == 2 and not clock.update()  # each message applied once

            wall = rclpy.create_node("polled_clock_wall", context=node.context)
            wall_inputs = PolledInputs(wall)
            try:
                idle = PolledSimClock(wall, wall_inputs)
                assert not idle.active and not idle.update()
                assert not wall.get_clock().ros_time_is_active
            finally:
                wall_inputs.destroy()
                wall.destroy_node()
        finally:
            inputs.destroy()
            sim.destroy_node()
