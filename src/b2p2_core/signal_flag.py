"""A stop request that a signal handler may set (no ROS).

Python runs a signal handler in the main thread, between two bytecodes of whatever that
thread was doing. ``threading.Event.set`` takes the event's lock; if the main thread was
inside ``Event.wait`` on the same event at that moment, it holds that lock and the handler
waits for it forever (the process then ignores every later SIGINT and SIGTERM).
:class:`SignalFlag` takes no lock: ``set`` stores a bool and writes one byte to a pipe,
``wait`` selects on the pipe.
"""

from __future__ import annotations

import os
import select


class SignalFlag:
    """Set once (from a signal handler or any thread); polled with :meth:`is_set`, waited on
    with :meth:`wait` (s) by any number of threads: what ``threading.Event`` offers, without
    its lock."""

    def __init__(self) -> None:
        self._set = False
        self._r, self._w = os.pipe()
        os.set_blocking(self._r, False)
        os.set_blocking(self._w, False)

    def set(self) -> None:
        self._set = True
        try:
            os.write(self._w, b"x")
        except OSError:  # full (already woken) or closed
            pass

    def is_set(self) -> bool:
        return self._set

    def wait(self, timeout: float | None = None) -> bool:
        """Until set or ``timeout`` s (None: no limit); True when set."""
        if not self._set and (timeout is None or timeout > 0):
            try:
                select.select([self._r], [], [], timeout)
            except (OSError, ValueError):  # closed
                pass
        return self._set

    def close(self) -> None:
        """Release the pipe; a later ``set`` only stores the bool (a handler may still run)."""
        fds, self._r, self._w = (self._r, self._w), -1, -1
        for fd in fds:
            try:
                os.close(fd)
            except OSError:
                pass
