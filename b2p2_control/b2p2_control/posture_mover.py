"""Moving the front part to a named posture along a path of the planner.

:class:`PostureMover` asks ``plan_path`` (robot ``b2p2``) for a path from the measured
posture (θ, l) to the named one, then streams the returned JointTrajectory to the tension
servo as relaxed-mode position set-points (b2p2_msgs/FrontPartCommand, ``source``
``posture:<name>`` by default): the set-point at each tick is on the straight segment
between two waypoints that the planner proved inside the feasible set, at the times it
stamped (the joints' velocity limits), so the servo is never asked for a posture outside
the band it guards anyway. At the path's end the last set-point is held until the measured
posture is within ``tolerance`` of it (reached), or ``settle_timeout`` s have passed (not
reached). The request waits for the first measured posture and the service, and a paving
still in progress is asked again every ``retry_s`` s, for ``plan_timeout`` s in all; any
other refusal, or :meth:`cancel`, ends the motion where it is (the servo holds the front
part after its command timeout). Times on the node's clock.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from rclpy.node import Node

from b2p2_control.control_clock import create_periodic
from b2p2_core.planning.execution import TimedPath
from b2p2_core.postures import Posture
from b2p2_msgs.msg import FrontPartCommand
from b2p2_msgs.srv import PlanPath

JOINTS = ("front_joint", "elongation_joint")


class PostureMover:
    """A plan_path client and a follower of its trajectories, on ``node``'s executor.

    ``measured()``: the current (θ rad, l m), or None when not known yet. ``on_done(name, ok,
    message)`` (or None): once per :meth:`start`, when the posture is reached or the motion
    ends; the node's log says which, either way.
    The commands' ``source`` is ``source_prefix`` + the posture's name."""

    def __init__(self, node: Node, publish: Callable[[FrontPartCommand], None], postures: dict[str, Posture],
                 measured: Callable[[], tuple[float, float] | None],
                 on_done: Callable[[str, bool, str], None] | None, rate_hz: float = 50.0, retry_s: float = 1.0,
                 plan_timeout: float = 30.0, robot_name: str = "b2p2", source_prefix: str = "posture:",
                 tolerance: tuple[float, float] = (0.01, 0.001), settle_timeout: float = 3.0) -> None:
        self.node, self.publish, self.postures = node, publish, postures
        self.measured, self.on_done = measured, on_done
        self.retry_s, self.plan_timeout, self.robot_name = retry_s, plan_timeout, robot_name
        self.source_prefix = source_prefix  # the commands' source: prefix + posture name
        # reached: the measured posture within (rad, m) of the goal, at most settle_timeout s after the
        # path's end (the last set-point is held meanwhile: the joints lag their set-points)
        self.tolerance, self.settle_timeout = tolerance, settle_timeout
        self.client = node.create_client(PlanPath, "plan_path")
        # on the node's clock: simulated time ticks it from /clock (b2p2_control.control_clock)
        self.ticker = create_periodic(node, 1.0 / rate_hz, self._tick)
        self.name = ""             # the posture under way ("" = none)
        self.path: TimedPath | None = None
        self._t0 = 0.0             # s (node clock) of the path's start
        self._asked_at = 0.0       # s (node clock) of the first plan_path request of this motion
        self._retry_at = math.inf  # s (node clock) of the next request after PAVING_IN_PROGRESS
        self._token = 0            # bumped at every end of a motion: late replies are ignored

    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def start(self, name: str) -> str:
        """Begin moving to posture ``name``; "" or why not (the motion does not start)."""
        if name not in self.postures:
            return f"unknown posture {name!r} (known: {', '.join(sorted(self.postures))})"
        self.cancel(f"replaced by {name}")
        self.name = name
        self._asked_at = self._retry_at = self._now()  # the tick asks (once the posture is measured)
        return ""

    def cancel(self, reason: str) -> None:
        """Stop following (the last set-point stays the servo's); ``reason`` goes to on_done."""
        if self.name:
            self._finish(False, f"cancelled: {reason}")

    def close(self) -> None:
        """Stop ticking (the node is going away)."""
        self.ticker.cancel()

    def _finish(self, ok: bool, message: str) -> None:
        """The motion ends: nothing more is asked or published; the outcome is logged and
        ``on_done`` (if any) told."""
        name = self.name
        self.name, self.path, self._retry_at = "", None, math.inf
        self._token += 1
        # one call site per severity: rclpy refuses a severity change at the same call site
        if ok:
            self.node.get_logger().info(f"posture {name}: {message}")
        else:
            self.node.get_logger().warning(f"posture {name}: {message}")
        if self.on_done is not None:
            self.on_done(name, ok, message)

    def _request(self) -> None:
        now = self.measured()
        waited = self._now() - self._asked_at
        if now is None or not self.client.service_is_ready():
            if waited + self.retry_s > self.plan_timeout:
                self._finish(False, "the front part's posture is not known (no front_part/state)" if now is None
                             else "plan_path is not available (is the planner running?)")
            else:
                self._retry_at = self._now() + 0.1
            return
        goal = self.postures[self.name]
        req = PlanPath.Request()
        req.robot.name = self.robot_name
        req.start = [float(now[0]), float(now[1])]
        req.goal = [goal.theta, goal.elongation]
        req.smooth = True
        token = self._token
        self.client.call_async(req).add_done_callback(lambda fut: self._planned(fut, token))

    def _planned(self, fut, token: int) -> None:
        if token != self._token:
            return  # cancelled or restarted meanwhile
        res = fut.result()
        if res is None:
            self._finish(False, "plan_path: no reply")
            return
        if res.error_code == PlanPath.Response.PAVING_IN_PROGRESS and \
                self._now() - self._asked_at + self.retry_s <= self.plan_timeout:
            self._retry_at = self._now() + self.retry_s  # the tick asks again then
            return
        if not res.success:
            self._finish(False, f"plan_path refused (code {res.error_code}): {res.message}")
            return
        try:
            cols = [list(res.trajectory.joint_names).index(j) for j in JOINTS]
            self.path = TimedPath.of([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
                                      for p in res.trajectory.points],
                                     [[p.positions[c] for c in cols] for p in res.trajectory.points])
        except (ValueError, IndexError) as exc:
            self._finish(False, f"plan_path: unusable trajectory: {exc}")
            return
        self._t0 = self._now()

    def _tick(self) -> None:
        if not self.name:
            return
        now = self._now()
        if self.path is None:  # waiting to ask (first, or again: paving in progress, posture not known yet)
            if now >= self._retry_at:
                self._retry_at = math.inf
                self._request()
            return
        t = now - self._t0
        theta, elongation = self.path.at(t)
        msg = FrontPartCommand(mode=FrontPartCommand.MODE_RELAXED, command_type=FrontPartCommand.COMMAND_POSITION,
                               theta=float(theta), elongation=float(elongation), source=f"{self.source_prefix}{self.name}")
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.publish(msg)
        if t < self.path.duration:
            return
        now_q = self.measured()
        off = (math.inf, math.inf) if now_q is None else (abs(now_q[0] - theta), abs(now_q[1] - elongation))
        if off[0] <= self.tolerance[0] and off[1] <= self.tolerance[1]:
            self._finish(True, f"reached in {t:.2f} s ({len(self.path.times)} waypoints, path {self.path.duration:.2f} s)")
        elif t > self.path.duration + self.settle_timeout:
            self._finish(False, f"not reached {self.settle_timeout:.1f} s after the path's end: theta off by "
                                f"{off[0]:.3f} rad, l by {off[1] * 1e3:.1f} mm")
