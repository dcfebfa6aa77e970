"""`ros2 run b2p2_control climb_mission`: engage the stair climber and watch the climb.

The mission of the main job: waits until the stair climber and the simulator's ground
truth are up, engages the climber (b2p2_msgs/srv/EngageClimber), then watches
sim/ground_truth and stair_climber/state. The simulator's ground truth is the judge.
Exit code: 0 when the robot reached the top (steps_climbed >= steps; with steps = 0,
the climber's DONE), 1 if it tipped over, the climber faulted or declared the top too
early, 2 on timeout, 3 if the graph never came up. `settle` and `timeout` are simulated
seconds read from the ground truth's own stamps (the judge's clock: no /clock needed).
"""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from b2p2_control.node_runtime import node_arguments
from b2p2_control.parameters import ParameterTable, declare_table
from b2p2_msgs.msg import ClimberState, GroundTruth
from b2p2_msgs.srv import EngageClimber

POLL_PERIOD = 0.2  # s (wall) between two looks at the climb once engaged

PARAMETERS: ParameterTable = {
    "steps": (10, "number of steps of the stair (0: rely on the climber's DONE state)", (0, 1000)),
    "timeout": (240.0, "s (simulated, ground-truth stamps) allowed from engagement to the top", (1.0, 36000.0)),
    "startup_timeout": (120.0, "s (wall time) allowed for the graph to come up", (1.0, 3600.0)),
    "settle": (2.0, "s (simulated, ground-truth stamps) to wait after the graph is up, before engaging",
               (0.0, 60.0)),
}


class ClimbMission(Node):
    """Engage, then watch until the top, a tip-over, a fault or the timeout."""

    def __init__(self) -> None:
        super().__init__("climb_mission")
        p = declare_table(self, PARAMETERS, read_only=False)
        self.settle = float(p["settle"])
        self.steps = int(p["steps"])
        self.timeout = float(p["timeout"])
        self.startup_timeout = float(p["startup_timeout"])
        self.truth: GroundTruth | None = None
        self.state: ClimberState | None = None
        self._truth_sub = self.create_subscription(GroundTruth, "sim/ground_truth", self._on_truth, 1)
        self._state_sub = self.create_subscription(ClimberState, "stair_climber/state", self._on_state, 1)
        self.engage = self.create_client(EngageClimber, "stair_climber/engage")
        self.result: int | None = None
        self.executor_: object | None = None
        self.truth_wall = 0.0
        self.last_steps = -1

    def _on_truth(self, msg: GroundTruth) -> None:
        self.truth = msg
        self.truth_wall = time.monotonic()

    def sim_now(self) -> float:
        """Simulated time of the newest ground truth, s (0 before the first)."""
        t = self.truth
        return 0.0 if t is None else t.header.stamp.sec + t.header.stamp.nanosec * 1e-9

    def _on_state(self, msg: ClimberState) -> None:
        self.state = msg

    def _poll(self) -> None:
        """Watching the climb: every POLL_PERIOD s (wall) take the newest ground truth and
        climber state. The executor is no longer spun, so the 50 Hz ground truth wakes
        nothing in between (the subscriptions keep the last sample only); the tip-over is
        latched in the ground truth and DONE / FAULT persist, so nothing is missed."""
        time.sleep(POLL_PERIOD)  # the judge's period
        for sub, on_msg in ((self._truth_sub, self._on_truth), (self._state_sub, self._on_state)):
            newest = None
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, False)) is not None:
                    newest = taken[0]
            if newest is not None:
                on_msg(newest)

    def run(self) -> int:
        from rclpy.experimental import EventsExecutor

        executor = self.executor_ = EventsExecutor()
        executor.add_node(self)
        spin = lambda: executor.spin_once(timeout_sec=0.05)  # noqa: E731
        t0 = time.monotonic()
        while not (self.engage.service_is_ready() and self.truth is not None):
            if time.monotonic() - t0 > self.startup_timeout:
                self.get_logger().error("the stair climber or the simulator never came up")
                return 3
            spin()
        # Give every node time to see fresh sensor data before engaging.
        settle_from = self.sim_now()
        while self.sim_now() - settle_from < self.settle:
            if time.monotonic() - t0 > self.startup_timeout:
                self.get_logger().error("simulated time never advanced")
                return 3
            spin()
        # The climber refuses while its inputs are not yet fresh (drivers starting): ask again
        # once a second until it accepts or the start-up time is over.
        last_try = -1.0
        while True:
            if time.monotonic() - last_try >= 1.0:
                last_try = time.monotonic()
                future = self.engage.call_async(EngageClimber.Request(engage=True, source="climb_mission"))
                call_deadline = time.monotonic() + 10.0
                while not future.done() and time.monotonic() < call_deadline:
                    spin()
                reply = future.result() if future.done() else None
                if reply is not None and reply.success:
                    break
                why = reply.message if reply else "no reply"
                if time.monotonic() - t0 > self.startup_timeout:
                    self.get_logger().error(f"engage refused: {why}")
                    return 3
                self.get_logger().info(f"engage refused for now ({why}); asking again", throttle_duration_sec=5.0)
            spin()
        self.get_logger().info(f"climber engaged: {reply.message}")
        start = self.sim_now()
        while True:
            self._poll()
            if time.monotonic() - self.truth_wall > 10.0:
                # The judge is gone (simulator killed or hung): sim time no longer advances.
                self.get_logger().error("no sim/ground_truth for 10 s (wall): the simulator is gone")
                return 3
            t = self.truth
            if t is not None and t.steps_climbed != self.last_steps:
                self.last_steps = t.steps_climbed
                self.get_logger().info(f"steps climbed: {t.steps_climbed}/{self.steps or '?'}")
            if t is not None and t.tipped_over:
                self.get_logger().error("the robot tipped over")
                return 1
            if self.state is not None and self.state.state == ClimberState.STATE_FAULT:
                self.get_logger().error(f"climber fault: {self.state.reason}")
                return 1
            if self.steps and t is not None and t.steps_climbed >= self.steps:
                self.get_logger().info(f"the robot reached the top ({t.steps_climbed} steps)")
                return 0
            if self.state is not None and self.state.state == ClimberState.STATE_DONE:
                if not self.steps:
                    self.get_logger().info("the climber reports the top")
                    return 0
                # The ground truth is the judge: a climber that stops early has failed.
                got = t.steps_climbed if t is not None else 0
                self.get_logger().error(f"the climber declared the top after {got}/{self.steps} steps")
                return 1
            if self.sim_now() - start > self.timeout:
                self.get_logger().error(f"timeout: {self.last_steps} steps in {self.timeout:.0f} s")
                return 2


def main(argv: list[str] | None = None) -> int:
    _, full = node_arguments("climb_mission", __doc__, argv)
    rclpy.init(args=full)
    node = ClimbMission()
    try:
        code = node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    finally:
        if node.executor_ is not None:
            node.executor_.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
