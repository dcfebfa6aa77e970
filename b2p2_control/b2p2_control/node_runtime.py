"""The one way our long-running nodes start, spin and stop (:func:`node_arguments`, :func:`run_node`).

A node's ``main`` is ``node_main(prog, __doc__, NodeClass, parameters=PARAMETERS)``: its
command line (``--help`` and ``--list-parameters`` without starting ROS), then
``run_node(NodeClass, full)``. A node with options of its own calls :func:`node_arguments`
with its parser, then :func:`run_node`. A node its caller builds and that may end its work by
itself (the bag recorder and player) uses :func:`stop_on_signals` and :func:`spin_until_stopped`,
and the climb mission, which runs its own loop to an outcome, :func:`stop_on_signals` and
:func:`close_node`: the same signals, the same stop in the same order.

:func:`run_node` runs one rclpy node until SIGINT / SIGTERM, then shuts it down cleanly.

rclpy's default signal handlers shut the context down as soon as the signal arrives, so a
node can no longer publish anything on the way out (the tension servo's final HOLD command
was lost that way). Here rclpy is initialised with ``SignalHandlerOptions.NO``
(:func:`init_ros`) and our own SIGINT / SIGTERM handlers only ask the spin loop to stop.
Then, in order, with the context still alive:

1. the spin loop returns (within ``poll_s``, the executor's wait timeout);
2. ``node.close()``, if the node has one: stop its threads, publish its last messages;
3. the executor and the node are destroyed, then the context's DDS participant, within
   ``DDS_TEARDOWN_S`` (:mod:`b2p2_control.dds_teardown`: Fast DDS's teardown can deadlock; one
   that does is left behind, said on stderr, and the process ends with its exit status at once
   instead of in its hanging interpreter exit), rclpy is shut down, the previous signal
   handlers are restored.

If the process still runs ``STUCK_STOP_S`` seconds after the stop began (in these steps or in
the interpreter's own teardown), the Python stack of every thread is written to stderr (the
node's log under the bringup; faulthandler's watchdog needs no GIL): a stop that hangs says
where, before the bringup's stop timeout (10 s) kills the process. Once step 2 is done nothing
is left to save: if the teardown that follows (the DDS entities', in rclpy) still hangs
``STUCK_EXIT_S`` seconds later, the watchdog writes the stacks and ends the process (exit
status 1), so that a node whose bringup died (SIGKILL: nobody is left to kill it) is not left
behind.

The exit code is 0 after a signal (a clean stop). An exception while building the node or
in a callback propagates (non-zero exit, traceback), after the same clean-up.
"""

from __future__ import annotations

import argparse
import faulthandler
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from b2p2_control.dds_teardown import deadlocked, destroy_nodes, exit_status, keep_participant
from b2p2_control.parameters import ParameterTable, format_table
from b2p2_core.signal_flag import SignalFlag

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
STUCK_STOP_S = 8.0  # s: a stop longer than this dumps every thread's stack to stderr
STUCK_EXIT_S = 20.0  # s: a teardown (after close()) longer than this ends the process, stacks on stderr


class StopRequest:
    """Set by the signal handlers (lock-free: b2p2_core.signal_flag); remembers which signal
    asked first."""

    def __init__(self, flag: SignalFlag | None = None, also: Callable[[], None] | None = None) -> None:
        self.flag = flag or SignalFlag()
        self.signum: int | None = None
        self.also = also  # called by the handler too (async-signal-safe)

    def __call__(self, signum: int, _frame: Any = None) -> None:
        if self.signum is None:
            self.signum = signum
        self.flag.set()
        if self.also is not None:
            self.also()

    def is_set(self) -> bool:
        return self.flag.is_set()

    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum is not None else "shutdown"


def without_ros_args(argv: Sequence[str]) -> list[str]:
    """``argv`` (program name first) without its ROS arguments nor the program name. A malformed
    ROS argument (``-p name:=`` with no value, ...) ends the program like a bad option: rcl's
    message on stderr, exit status 2, no traceback."""
    try:
        return remove_ros_args(list(argv))[1:]
    except _rclpy.RCLInvalidROSArgsError as exc:
        prog = Path(argv[0]).name if argv else "b2p2"
        print(f"{prog}: error: bad ROS arguments: {str(exc).split(', at ')[0]}", file=sys.stderr)
        raise SystemExit(2) from None


def node_arguments(prog: str, doc: str, argv: Sequence[str] | None = None,
                   parser: argparse.ArgumentParser | None = None, *, parameters: ParameterTable | None = None,
                   epilog: str | None = None) -> tuple[argparse.Namespace, list[str]]:
    """Parse the command line of node ``prog`` (``argv`` without the program name, default
    ``sys.argv[1:]``): ``--help`` prints the first paragraph of ``doc`` (and ``epilog``) and exits
    before any ROS start-up; with ``parameters`` (the node's table), ``--list-parameters``
    prints them and exits too. ``parser``: the node's own options (default: none). Returns
    (the parsed options, the full command line with its ROS arguments, for :func:`run_node`)."""
    full = list(sys.argv if argv is None else [prog, *argv])
    if parser is None:
        parser = argparse.ArgumentParser(prog=prog, description=doc.strip().split("\n\n")[0], epilog=epilog,
                                         formatter_class=argparse.RawDescriptionHelpFormatter)
    ros_epilog = "ROS arguments (--ros-args -p name:=value ...) are passed through."
    parser.epilog = f"{parser.epilog}\n{ros_epilog}" if parser.epilog else ros_epilog
    if parameters is not None:
        parser.add_argument("--list-parameters", action="store_true",
                            help="print the parameters (name = default  # description [range]) and exit")
    args = parser.parse_args(without_ros_args(full))
    if parameters is not None and args.list_parameters:
        print(format_table(parameters))
        raise SystemExit(0)
    return args, full


def node_main(prog: str, doc: str, factory: Callable[[], Any], *, parameters: ParameterTable | None = None,
              epilog: str | None = None, on_started: Callable[[Any], None] | None = None
              ) -> Callable[[Sequence[str] | None], int]:
    """The ``main(argv=None) -> int`` of a long-running node: its command line
    (:func:`node_arguments`), then :func:`run_node` of ``factory``."""

    def main(argv: Sequence[str] | None = None) -> int:
        _, full = node_arguments(prog, doc, argv, parameters=parameters, epilog=epilog)
        return run_node(factory, full, on_started=on_started)

    return main


def run_node(factory: Callable[[], Any], args: Sequence[str], *, on_started: Callable[[Any], None] | None = None,
             poll_s: float = 0.05, main_loop: bool = False,
             start_errors: tuple[type[BaseException], ...] = ()) -> int:
    """Init rclpy with ``args`` (ROS arguments included), build ``factory()``, spin it on a
    events executor (rclpy's C++ EventsExecutor: a fraction of the CPU a Python executor
    spends per callback) in this (main) thread until SIGINT / SIGTERM or an external
    shutdown, then close it cleanly (see the module docstring). ``on_started(node)`` runs
    in this thread before spinning (e.g. to set this thread's scheduling policy).
    ``poll_s``: executor wait timeout, s, hence the longest delay between a signal and the
    start of the shutdown.

    ``main_loop``: the node's ``run()`` owns this thread instead (the simulator's physics
    loop) until its ``stop()``, which a signal calls (it must be async-signal-safe); the
    executor spins in a thread of its own, joined before ``close()``. ``start_errors``:
    exceptions of ``factory()`` that are a bad configuration, not a bug: one line
    "<prog>: cannot start: ..." on stderr and exit code 2 instead of a traceback.
    Returns the exit code (0 after a stop), through :func:`exit_status`."""
    stop = StopRequest()
    code = 0
    # Installed before rclpy.init: a signal during start-up also ends in a clean stop.
    previous = {s: signal.signal(s, stop) for s in STOP_SIGNALS}
    node = None
    executor = None
    spinner = None
    try:
        init_ros(args)
        if not stop.is_set():
            try:
                node = factory()
            except start_errors as exc:
                print(f"{Path(args[0]).name if args else 'node'}: cannot start: {exc}", file=sys.stderr)
                code = 2
        if node is not None and on_started is not None and not stop.is_set():
            on_started(node)
        if node is not None and not stop.is_set():
            executor = EventsExecutor()
            executor.add_node(node)
            if main_loop:
                stop.also = node.stop
                if stop.is_set():  # a signal just before: run() must not start for good
                    node.stop()
                spinner = threading.Thread(target=_spin, args=(executor, stop, poll_s), name="executor", daemon=True)
                spinner.start()
                node.run()
            else:
                _spin(executor, stop, poll_s)
    except ExternalShutdownException:
        pass
    finally:
        try:
            if node is not None and stop.is_set():
                node.get_logger().info(f"{stop.name()} received: stopping")
            if spinner is not None:
                stop.flag.set()
                executor.wake()
                spinner.join(timeout=5.0)
            close_node(node, executor, getattr(node, "close", None))
        finally:
            for s, h in previous.items():
                signal.signal(s, h)
    return exit_status(code)


def init_ros(args: Sequence[str]) -> None:
    """rclpy's default context for a node of ours, from ``args`` (its command line, ROS
    arguments included): rclpy's signal handlers left out (ours stop the node: :func:`run_node`,
    :func:`stop_on_signals`) and the context's DDS participant kept until :func:`close_node`
    (:func:`b2p2_control.dds_teardown.keep_participant`)."""
    rclpy.init(args=list(args), signal_handler_options=SignalHandlerOptions.NO)
    keep_participant()


def stop_on_signals(stop: SignalFlag, on_stop: Callable[[], None] | None = None) -> None:
    """For a node built before rclpy spins (the bag recorder and player): SIGINT and SIGTERM set
    ``stop``, then call ``on_stop`` (e.g. to wake a waiting thread). Use with :func:`init_ros`
    and :func:`spin_until_stopped`."""

    handler = StopRequest(stop, on_stop)
    for s in STOP_SIGNALS:
        signal.signal(s, handler)


def spin_until_stopped(node: Any, stop: SignalFlag, finish: Callable[[], None], period: float = 0.1) -> None:
    """:func:`run_node`'s spin and stop for a node built by its caller: spin ``node`` on an events
    executor until ``stop`` is set (by a signal, or by the node itself when its work is done) or
    rclpy shuts down; then set ``stop`` and close as run_node does (``finish()`` in place of
    ``close()``). ``period`` (s) bounds how long a stop request waits."""
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        _spin(executor, stop, period)
    finally:
        stop.set()
        close_node(node, executor, finish)


def _spin(executor: Any, stop: StopRequest | SignalFlag, poll_s: float) -> None:
    """Callbacks until ``stop`` or the context's shutdown (``stop`` checked every ``poll_s``)."""
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=poll_s)
    except ExternalShutdownException:
        pass


def close_node(node: Any, executor: Any, finish: Callable[[], None] | None = None) -> None:
    """The stop, in order: ``finish()`` with the context alive (threads joined, last messages,
    files closed), then the executor, the node, the context's DDS participant (bounded:
    :mod:`b2p2_control.dds_teardown`) and rclpy, even if ``finish`` raises; every thread's stack
    on stderr if the process still runs ``STUCK_STOP_S`` s later, and the process ended (exit
    status 1) if the teardown after ``finish()`` still runs ``STUCK_EXIT_S`` s later. The
    caller returns its exit code through :func:`exit_status`."""
    faulthandler.dump_traceback_later(STUCK_STOP_S, exit=False, file=sys.stderr)
    try:
        try:
            if finish is not None:
                finish()
        finally:
            # nothing is left to save: a teardown that hangs (in DDS) must not keep the process
            faulthandler.dump_traceback_later(STUCK_EXIT_S, exit=True, file=sys.stderr)
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            if node is None:
                destroy_nodes()  # the participant still goes last, bounded
            else:
                destroy_nodes(node, context=node.context)
    finally:
        if not deadlocked():
            rclpy.try_shutdown()
        elif (exc := sys.exc_info()[1]) is not None:  # the interpreter's exit would hang: end it here
            if isinstance(exc, SystemExit):
                exit_status(exc.code if isinstance(exc.code, int) else 1)
            traceback.print_exc()
            exit_status(1)
        # torn down: back to a dump only, for a hang in the interpreter's own exit
        faulthandler.dump_traceback_later(STUCK_STOP_S, exit=False, file=sys.stderr)
