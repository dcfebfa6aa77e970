"""The clock of a node's watchdogs and control periods: simulated time in simulation.

With ``use_sim_time`` the simulator paces simulated time on the control stack (it holds
time while a node lags; see b2p2_core.sim.lockstep), so every watchdog and control period
of a node must be measured in simulated time: a starved machine then runs slower, never
differently. On the robot (``use_sim_time`` false) the same code measures the monotonic
wall clock, exactly as a hardware watchdog must.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from rclpy.clock import JumpThreshold
from rclpy.duration import Duration


def uses_sim_time(node: Any) -> bool:
    """True when the node's ROS clock is driven by /clock."""
    return bool(node.get_parameter("use_sim_time").value)


class ControlClock:
    """``now()`` in s: the node's ROS clock under use_sim_time, else ``time.monotonic``."""

    def __init__(self, node: Any) -> None:
        self.simulated = uses_sim_time(node)
        self._ros = node.get_clock()

    def now(self) -> float:
        if self.simulated:
            return self._ros.now().nanoseconds * 1e-9
        return time.monotonic()

    def describe(self) -> str:
        return "simulated time (/clock)" if self.simulated else "monotonic wall clock"


class Periodic:
    """Call ``callback()`` every ``period`` s of the node's clock (see :func:`create_periodic`)."""

    def __init__(self, node: Any, period: float, callback: Callable[[], None]) -> None:
        if not period > 0:
            raise ValueError("period must be > 0")
        self._period = float(period)
        self._callback = callback
        self._cancelled = False
        self._timer = None
        self._jump = None
        self._next: int | None = None  # index of the next grid deadline (simulated time)
        self._logger = node.get_logger()
        self.errors = 0
        self.simulated = uses_sim_time(node)
        if self.simulated:
            self._clock = node.get_clock()
            # every /clock update is a forward "jump" of at least 1 ns
            self._jump = self._clock.create_jump_callback(
                JumpThreshold(min_forward=Duration(nanoseconds=1), min_backward=None, on_clock_change=False),
                post_callback=self._on_clock)
        else:
            self._timer = node.create_timer(self._period, callback)

    @property
    def period(self) -> float:
        return self._period

    @period.setter
    def period(self, value: float) -> None:
        if not value > 0:
            raise ValueError("period must be > 0")
        self._period = float(value)
        if self._timer is not None:
            self._timer.timer_period_ns = int(self._period * 1e9)

    def _on_clock(self, _jump: Any) -> None:
        if self._cancelled:
            return
        # Deadlines on the grid k·period of simulated time, like the simulator's /clock
        # boundaries, so that a 100 Hz callback fires once per 100 Hz /clock message even
        # though the published times are physics steps (1/240 s) just past each boundary.
        k = math.floor(self._clock.now().nanoseconds * 1e-9 / self._period + 1e-6)
        if self._next is None or k < self._next - 1:  # first update, or time went back (reset)
            self._next = k + 1
            return
        if k < self._next:
            return
        self._next = k + 1  # missed periods are skipped, never run in a burst (as rcl timers)
        try:
            self._callback()
        except Exception as exc:  # noqa: BLE001 - inside the /clock callback: never break the time source
            self.errors += 1
            self._logger.error(f"periodic callback: {exc.__class__.__name__}: {exc}", throttle_duration_sec=2.0)

    def cancel(self) -> None:
        self._cancelled = True
        if self._timer is not None:
            self._timer.cancel()
        if self._jump is not None:
            self._jump.unregister()
            self._jump = None


def create_periodic(node: Any, period: float, callback: Callable[[], None]) -> Periodic:
    """A periodic callback on the node's clock, ``period`` in s.

    On the robot: an ordinary rclpy timer. With use_sim_time: called from the node's /clock
    updates (a clock jump callback), at the first update at or past each deadline. rclpy's
    events executor does not re-arm ROS-time timers when simulated time stops and restarts
    (rclcpp's TimersManager has no simulation clock), and simulated time does stop here:
    the simulator holds it while a node lags.
    """
    return Periodic(node, period, callback)
