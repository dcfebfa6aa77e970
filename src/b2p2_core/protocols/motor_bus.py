"""Every motor board's cycle served by one thread (no ROS).

Each board has its own serial port, and a cycle (command, reply, retries) takes a few ms of
line time, so the boards are talked to at the same time. One thread per board did that at
the cost of four thread wake-ups (and GIL hand-overs) per board and period; here one thread
runs every board's cycle as steps (:meth:`MotorChannel.cycle_steps`) and waits for all of
their ports in one ``select``. A board that is slow (timeouts, retries) delays only its own
cycle: the others start theirs at every period while its cycle goes on.

``start(i, cmd)`` begins a cycle of channel ``i`` (if its previous one has ended); ``serve``
feeds the running cycles what their ports send, and their deadlines, until a given time;
``wake()`` (from any thread) makes ``serve`` return early. ``on_end(i)`` is called, on the
serving thread, when a cycle of channel ``i`` ends.
"""

from __future__ import annotations

import os
import select
from collections.abc import Callable, Collection, Sequence

from b2p2_core.protocols.motor_board_client import Steps
from b2p2_core.protocols.motor_link import JointCommand, MotorChannel


class MotorBus:
    """The cycles of ``channels``, served together. Times are on ``clock`` (s)."""

    def __init__(self, channels: Sequence[MotorChannel], clock: Callable[[], float],
                 on_end: Callable[[int], None] | None = None) -> None:
        self.channels = list(channels)
        self.clock = clock
        self.on_end = on_end
        self._steps: list[Steps[None] | None] = [None] * len(self.channels)
        self._deadline = [0.0] * len(self.channels)
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)

    def idle(self, i: int) -> bool:
        """Channel ``i`` has no cycle running."""
        return self._steps[i] is None

    def start(self, i: int, cmd: JointCommand) -> None:
        """Begin a cycle of channel ``i`` with ``cmd`` (ValueError if one is running)."""
        if self._steps[i] is not None:
            raise ValueError(f"{self.channels[i].name}: a cycle is already running")
        steps = self.channels[i].cycle_steps(cmd)
        try:
            self._deadline[i] = next(steps)
        except StopIteration:
            self._ended(i)
            return
        self._steps[i] = steps

    def serve(self, until: float, done: Collection[int] = ()) -> None:
        """Run the cycles until ``until``, or until every channel of ``done`` (if any) is
        idle, or until :meth:`wake`. With nothing running, waits (for ``until`` or wake)."""
        while True:
            if done and all(self._steps[i] is None for i in done):
                return
            now = self.clock()
            if now >= until:
                return
            fds: dict[int, int] = {}
            wait = until - now
            for i, steps in enumerate(self._steps):
                if steps is None:
                    continue
                wait = min(wait, max(0.0, self._deadline[i] - now))
                fd = self.channels[i].link.fileno()
                if fd is not None:
                    fds[fd] = i
            ready = select.select([self._wake_r, *fds], [], [], wait)[0]
            if self._wake_r in ready:
                self._drain_wake()
                return
            readable = {fds[fd] for fd in ready}
            now = self.clock()
            for i, steps in enumerate(self._steps):
                if steps is None:
                    continue
                if i in readable:
                    data = self.channels[i].link.read_ready(256)
                elif now >= self._deadline[i]:
                    data = b""
                else:
                    continue
                try:
                    self._deadline[i] = steps.send(data)
                except StopIteration:
                    self._steps[i] = None
                    self._ended(i)

    def wake(self) -> None:
        """Make the running (or next) :meth:`serve` return; safe from any thread."""
        try:
            os.write(self._wake_w, b"w")
        except BlockingIOError:
            pass  # already woken: the pipe is full of wake-ups

    def _drain_wake(self) -> None:
        try:
            while os.read(self._wake_r, 64):
                pass
        except BlockingIOError:
            pass

    def _ended(self, i: int) -> None:
        if self.on_end is not None:
            self.on_end(i)

    def close(self) -> None:
        """End the running cycles where they are and release the wake-up pipe."""
        for i, steps in enumerate(self._steps):
            if steps is not None:
                steps.close()
                self._steps[i] = None
        for fd in (self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass
