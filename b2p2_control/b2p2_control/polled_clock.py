"""Simulated time taken by a node's own thread, not by a callback per /clock message.

With ``use_sim_time`` rclpy's time source subscribes to /clock and the executor calls it
back for every message: 100 a second here (the simulator's clock rate), each one a wake-up
of the node's executor thread (about 0.03 core per process on the 2-core machine, README,
"What a message costs"). A node that wakes on its own inputs anyway (the sensor board's
serial reader at every frame, the recorder's take loop every 20 ms) can take /clock
itself when it wakes: :class:`PolledSimClock` removes the time source's subscription and
sets the node's ROS clock (``node.get_clock()``: stamps, timers and jump callbacks on it)
from the newest /clock message the node took. Between two takes the clock stands still,
as it does between two /clock messages with rclpy's time source. Jump callbacks (the
periodic callbacks of b2p2_control.control_clock) then run on the thread that updates.

Without ``use_sim_time`` it does nothing. If ``use_sim_time`` is changed at run time,
rclpy's time source takes /clock again with its own subscription (correct, not cheaper).
"""

from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time_source import CLOCK_TOPIC, TimeSource
from rosgraph_msgs.msg import Clock

from b2p2_control.control_clock import uses_sim_time
from b2p2_control.polled_inputs import PolledInputs

#: the QoS of rclpy's own /clock subscription: the newest message only
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


class PolledSimClock:
    """The ROS clock of ``node`` set by :meth:`update` (from ``inputs``) or :meth:`set`."""

    def __init__(self, node: Node, inputs: PolledInputs | None = None) -> None:
        self.active = uses_sim_time(node)
        self.updates = 0  # /clock messages applied
        self._topic = None
        if not self.active:
            return
        for sub in list(node.subscriptions):
            if isinstance(getattr(sub.callback, "__self__", None), TimeSource):
                node.destroy_subscription(sub)
        self._source = TimeSource()  # no node: no subscription of its own
        self._source.attach_clock(node.get_clock())
        self._source.ros_time_is_active = True
        if inputs is not None:
            self._topic = inputs.topic(Clock, CLOCK_TOPIC, CLOCK_QOS, lambda: 0.0)

    def set(self, msg: Clock) -> None:
        """Set the node's clock to ``msg.clock`` (call on the thread that owns the updates)."""
        self._source.clock_callback(msg)
        self.updates += 1

    def update(self) -> bool:
        """Take the newest /clock message that came since the last call and set the clock
        from it; True if one came (always False without ``use_sim_time`` or ``inputs``)."""
        if self._topic is None:
            return False
        got = self._topic.take_newest()
        if got is None:
            return False
        self.set(got[0])
        return True
