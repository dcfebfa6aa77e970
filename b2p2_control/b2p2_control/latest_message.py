"""The newest message of a topic, decoded only when the node reads it.

For inputs a node samples at its own rate (the 20 Hz climber reading 100 Hz inclinometers
and joint states): the subscription takes each message serialized, which spares the
conversion of every message to Python objects (measured here: an Imu costs about 220 µs
of CPU per message converted, 130 µs serialized), and :meth:`LatestMessage.take` decodes
the newest one, once. The reception time of that newest message is kept, so staleness
checks see exactly what they saw with a callback per message.
"""

from __future__ import annotations

from typing import Any, Callable, Generic, TypeVar

from rclpy.serialization import deserialize_message

MsgT = TypeVar("MsgT")


class LatestMessage(Generic[MsgT]):
    """Keep the newest serialized message of ``topic``; ``clock()`` stamps its reception (s)."""

    def __init__(self, node: Any, msg_type: type[MsgT], topic: str, qos: Any, clock: Callable[[], float],
                 callback_group: Any = None) -> None:
        self._type = msg_type
        self._clock = clock
        self._newest: tuple[bytes, float] | None = None
        self._taken: tuple[bytes, float] | None = None
        self.received = 0  # messages received, taken or not
        self.subscription = node.create_subscription(msg_type, topic, self._on_message, qos, raw=True,
                                                     callback_group=callback_group)

    def _on_message(self, data: bytes) -> None:
        self._newest = (data, self._clock())  # one assignment: safe to read from another thread
        self.received += 1

    def take(self) -> tuple[MsgT, float] | None:
        """(newest message not taken yet, when it was received in s), or None if none came since."""
        newest = self._newest
        if newest is None or newest is self._taken:
            return None
        self._taken = newest
        return deserialize_message(newest[0], self._type), newest[1]
