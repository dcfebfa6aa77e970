"""The end of a process's DDS participant, bounded in time (:class:`ParticipantKeeper`).

rmw_fastrtps destroys a context's DDS participant with the context's last node. With the Fast DDS
of the Jazzy PyPI wheels that destruction can deadlock: it first removes the participant's
listener, waiting "until the end of time" for the listener callbacks in flight; that deadline
overflows in libstdc++'s fallback for a steady-clock wait (no ``pthread_cond_clockwait`` in that
build), the wait fails at once without releasing its mutex and spins, holding it, while the
discovery callback in flight waits for the same mutex to say it is done. A process whose last
node goes while a participant is being discovered (another node of the stack stopping at the
same moment) then spins one core forever, holding the GIL inside rclpy's ``destroy_node``.

A :class:`ParticipantKeeper` is a hidden node made with the context (:func:`keep_participant`,
right after ``rclpy.init``): the process's nodes are destroyed by rclpy as usual while the
participant lives on, whatever ends them. The keeper goes last (:func:`destroy_nodes`), its
``rcl_node_fini`` called through ctypes (which releases the GIL) in a thread of its own: if it
has not returned within ``timeout_s``, the participant is deadlocked, the caller knows
(:meth:`ParticipantKeeper.release` returns False, :func:`deadlocked` True), and
:func:`exit_status` ends the process with its status instead of letting the interpreter's own
exit (rclpy's context, Fast DDS's singletons) wait on that participant forever.
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading
from typing import Any

import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.parameter import Parameter
from rclpy.utilities import get_default_context

#: s a participant's teardown may take before it is taken as deadlocked: over 10 times the
#: slowest one seen, 0.25 s (``./b2p2 bench teardown``, 6 nodes stopped together: p50 18 ms idle,
#: 24 ms with two cores spinning); a deadlocked one was still there 17 s later.
DDS_TEARDOWN_S = 3.0
KEEPER_NODE = "_b2p2_participant_keeper"  # a leading underscore: hidden from node lists

_deadlocked = threading.Event()


def _rcl_node_fini(pointer: int) -> int:
    """rcl's ``rcl_node_fini`` of the ``rcl_node_t`` at ``pointer``, without the GIL."""
    # looked up through rclpy's own extension: the very librcl it links, whatever its file name
    fini = ctypes.CDLL(rclpy_implementation.__file__).rcl_node_fini
    fini.argtypes, fini.restype = [ctypes.c_void_p], ctypes.c_int
    return fini(pointer)


class ParticipantKeeper:
    """A hidden node ``name`` in ``context`` (default: rclpy's) that keeps its DDS participant
    alive until :meth:`release`; ``node`` may be used meanwhile (e.g. for the graph)."""

    def __init__(self, context: Any = None, name: str = KEEPER_NODE) -> None:
        self.node = rclpy.create_node(
            name, context=context, enable_rosout=False, start_parameter_services=False,
            use_global_arguments=False,
            parameter_overrides=[Parameter("start_type_description_service", value=False)])

    def release(self, timeout_s: float | None = None) -> bool:
        """Destroy the keeper, hence the participant if no other node is left, within
        ``timeout_s`` s (default ``DDS_TEARDOWN_S``). False if that teardown is deadlocked (it
        is left behind, in a daemon thread, and :func:`exit_status` will not wait for it)."""
        timeout_s = DDS_TEARDOWN_S if timeout_s is None else timeout_s
        node = self.node
        for publisher in list(node.publishers):  # rcl's fini of the node wants its entities gone first
            node.destroy_publisher(publisher)
        returned: list[int] = []
        fini = threading.Thread(target=lambda: returned.append(_rcl_node_fini(node.handle.pointer)),
                                name="dds-participant-teardown", daemon=True)
        fini.start()
        fini.join(timeout_s)
        if fini.is_alive():
            _deadlocked.set()
            print(f"DDS participant teardown still running after {timeout_s:g} s (a Fast DDS deadlock): "
                  "the process ends without it", file=sys.stderr, flush=True)
            return False
        if returned != [0]:
            print(f"DDS participant teardown failed (rcl_node_fini returned {returned})", file=sys.stderr, flush=True)
        node.destroy_node()  # rclpy's handle: a second rcl_node_fini is a no-op
        return True


_keepers: dict[Any, ParticipantKeeper] = {}  # by context


def keep_participant(context: Any = None) -> None:
    """Give ``context`` (default: rclpy's; initialised) its keeper, once: call it right after
    ``rclpy.init``, before any node of the context may go."""
    context = get_default_context() if context is None else context
    if context not in _keepers:
        _keepers[context] = ParticipantKeeper(context)


def destroy_nodes(*nodes: Any, context: Any = None, timeout_s: float | None = None) -> bool:
    """Destroy ``nodes`` (their own ``destroy_node``), then the DDS participant of their
    ``context`` (default: rclpy's) within ``timeout_s`` s (default ``DDS_TEARDOWN_S``), through
    the context's keeper (:func:`keep_participant`; made now if it has none and is not shut
    down). False if that teardown is deadlocked (:meth:`ParticipantKeeper.release`). A context
    shut down without a keeper cannot make one: its nodes then go as they are, unbounded."""
    context = get_default_context() if context is None else context
    if context not in _keepers and context.ok():
        keep_participant(context)
    keeper = _keepers.pop(context, None)
    try:
        for node in nodes:
            node.destroy_node()
    finally:
        released = keeper is None or keeper.release(timeout_s)
    return released


def deadlocked() -> bool:
    """True once a participant's teardown of this process has deadlocked."""
    return _deadlocked.is_set()


def exit_status(code: int) -> int:
    """``code``, for ``sys.exit``; or, if a participant's teardown deadlocked, the end of the
    process right now with ``code`` (standard streams flushed) since its normal exit would hang."""
    if _deadlocked.is_set():
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)
    return code
