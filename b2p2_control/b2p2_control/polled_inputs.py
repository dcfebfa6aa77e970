"""Input topics a node reads at its own rate: taken when it reads them, not by callbacks.

For inputs a node samples at its own rate (the 20 Hz climber reading 100 Hz inclinometers
and joint states, a driver reading the newest command at each board cycle). A callback per
message wakes the node's executor thread for every message, and each wake-up of a thread
costs CPU (measured here: 50-150 µs, several times what the message itself costs); taken
at the node's rate, the messages wait in their DDS history and the node wakes only for its
own period. The subscriptions live on a hidden node (``_<node>_inputs``, not listed by
``ros2 node list``) that no executor spins; their topic names are resolved by the node
itself, so its namespace and remappings apply, while the hidden node ignores the
process-wide arguments (a ``__node:=`` renaming would give it the node's own name).

Reception time: a message is stamped with the node's clock when it is taken, so it is
at most one reading period younger than with a callback (the climber's 50 ms against its
0.5 s sensor timeout). A message that is not read in time is replaced by newer ones up to
the subscription's depth (``keep_last``): a node that needs every message takes them all
(:meth:`PolledTopic.take_all`) often enough for its depth.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

from rclpy.node import Node
from rclpy.serialization import deserialize_message

MsgT = TypeVar("MsgT")


def never_called(_msg: Any) -> None:
    """Callback of a subscription whose node no executor spins (its messages are taken)."""


class PolledTopic(Generic[MsgT]):
    """One topic read by :meth:`take_newest` or :meth:`take_all`; ``clock()`` in s."""

    def __init__(self, node: Node, msg_type: type[MsgT], topic: str, qos: Any, clock: Callable[[], float]) -> None:
        self._type = msg_type
        self._clock = clock
        self.received = 0  # messages taken so far
        self.subscription = node.create_subscription(msg_type, topic, never_called, qos, raw=True)

    def _take_raw(self) -> list[bytes]:
        handle, out = self.subscription.handle, []
        with handle:
            while True:
                taken = handle.take_message(self._type, True)
                if taken is None:
                    break
                out.append(taken[0])
        self.received += len(out)
        return out

    def take_newest(self) -> tuple[MsgT, float] | None:
        """(the newest message that came since the last take, now in s), or None."""
        raw = self._take_raw()
        if not raw:
            return None
        return deserialize_message(raw[-1], self._type), self._clock()

    def take_all(self) -> list[tuple[MsgT, float]]:
        """Every message that came since the last take (up to the depth), oldest first."""
        raw = self._take_raw()
        if not raw:
            return []
        now = self._clock()
        return [(deserialize_message(r, self._type), now) for r in raw]


class PolledInputs:
    """The hidden node of ``node``'s polled topics; :meth:`destroy` with the node."""

    def __init__(self, node: Node) -> None:
        self._owner = node
        self.node = Node(f"_{node.get_name()}_inputs", namespace=node.get_namespace(), context=node.context,
                         start_parameter_services=False, enable_rosout=False, use_global_arguments=False)

    def topic(self, msg_type: type[MsgT], topic: str, qos: Any, clock: Callable[[], float]) -> PolledTopic[MsgT]:
        """A polled subscription to ``topic``, named as ``node`` would name it."""
        return PolledTopic(self.node, msg_type, self._owner.resolve_topic_name(topic), qos, clock)

    def destroy(self) -> None:
        self.node.destroy_node()
