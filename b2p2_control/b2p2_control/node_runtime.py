"""The one way our long-running nodes start, spin and stop (:func:`node_arguments`, :func:`run_node`).

``main()`` of a node is ``args, full = node_arguments(prog, __doc__, argv)`` (its own
command line, ``--help`` without starting ROS), then ``run_node(Factory, full)``.

:func:`run_node` runs one rclpy node until SIGINT / SIGTERM, then shuts it down cleanly.

rclpy's default signal handlers shut the context down as soon as the signal arrives, so a
node can no longer publish anything on the way out (the tension servo's final HOLD command
was lost that way). Here rclpy is initialised with ``SignalHandlerOptions.NO`` and our own
SIGINT / SIGTERM handlers only ask the spin loop to stop. Then, in order, with the context
still alive:

1. the spin loop returns (within ``poll_s``, the executor's wait timeout);
2. ``node.close()``, if the node has one: stop its threads, publish its last messages;
3. the executor and the node are destroyed, rclpy is shut down, the previous signal
   handlers are restored.

If the process still runs ``STUCK_STOP_S`` seconds after the stop began (in these steps or in
the interpreter's own teardown), the Python stack of every thread is written to stderr (the
node's log under the bringup; faulthandler's watchdog needs no GIL): a stop that hangs says
where, before the bringup's stop timeout (10 s) kills the process.

The exit code is 0 after a signal (a clean stop). An exception while building the node or
in a callback propagates (non-zero exit, traceback), after the same clean-up.
"""

from __future__ import annotations

import argparse
import faulthandler
import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.utilities import remove_ros_args

from b2p2_core.signal_flag import SignalFlag

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
STUCK_STOP_S = 8.0  # s: a stop longer than this dumps every thread's stack to stderr


class StopRequest:
    """Set by the signal handlers (lock-free: b2p2_core.signal_flag); remembers which signal
    asked first."""

    def __init__(self) -> None:
        self.flag = SignalFlag()
        self.signum: int | None = None

    def __call__(self, signum: int, _frame: Any = None) -> None:
        if self.signum is None:
            self.signum = signum
        self.flag.set()

    def is_set(self) -> bool:
        return self.flag.is_set()

    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum is not None else "shutdown"


def node_arguments(prog: str, doc: str, argv: Sequence[str] | None = None,
                   parser: argparse.ArgumentParser | None = None) -> tuple[argparse.Namespace, list[str]]:
    """Parse the command line of node ``prog`` (``argv`` without the program name, default
    ``sys.argv[1:]``): ``--help`` prints the first paragraph of ``doc`` and exits before any
    ROS start-up. ``parser``: the node's own options (default: none). Returns (the parsed
    options, the full command line with its ROS arguments, for :func:`run_node`)."""
    full = list(sys.argv if argv is None else [prog, *argv])
    if parser is None:
        parser = argparse.ArgumentParser(prog=prog, description=doc.strip().split("\n\n")[0],
                                         formatter_class=argparse.RawDescriptionHelpFormatter)
    if parser.epilog is None:
        parser.epilog = "ROS arguments (--ros-args -p name:=value ...) are passed through."
    return parser.parse_args(remove_ros_args(full)[1:]), full


def run_node(factory: Callable[[], Any], args: Sequence[str], *, on_started: Callable[[Any], None] | None = None,
             poll_s: float = 0.05) -> int:
    """Init rclpy with ``args`` (ROS arguments included), build ``factory()``, spin it on a
    events executor (rclpy's C++ EventsExecutor: a fraction of the CPU a Python executor
    spends per callback) in this (main) thread until SIGINT / SIGTERM or an external
    shutdown, then close it cleanly (see the module docstring). ``on_started(node)`` runs
    in this thread before spinning (e.g. to set this thread's scheduling policy).
    ``poll_s``: executor wait timeout, s, hence the longest delay between a signal and the
    start of the shutdown. Returns the exit code (0)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    stop = StopRequest()
    # Installed before rclpy.init: a signal during start-up also ends in a clean stop.
    previous = {s: signal.signal(s, stop) for s in STOP_SIGNALS}
    node = None
    executor = None
    try:
        rclpy.init(args=list(args), signal_handler_options=SignalHandlerOptions.NO)
        if not stop.is_set():
            node = factory()
        if node is not None and on_started is not None and not stop.is_set():
            on_started(node)
        if node is not None and not stop.is_set():
            executor = EventsExecutor()
            executor.add_node(node)
            while not stop.is_set() and rclpy.ok():
                executor.spin_once(timeout_sec=poll_s)
    except ExternalShutdownException:
        pass
    finally:
        faulthandler.dump_traceback_later(STUCK_STOP_S, exit=False, file=sys.stderr)
        try:
            if node is not None:
                if stop.is_set():
                    node.get_logger().info(f"{stop.name()} received: stopping")
                close = getattr(node, "close", None)
                if close is not None:
                    close()
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            if node is not None:
                node.destroy_node()
        finally:
            rclpy.try_shutdown()
            for s, h in previous.items():
                signal.signal(s, h)
    return 0
