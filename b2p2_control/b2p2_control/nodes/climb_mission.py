"""`ros2 run b2p2_control climb_mission`: engage the stair climber and watch the climb.

The mission of the main job: waits until the stair climber and the simulator's ground
truth are up, engages the climber (b2p2_msgs/srv/EngageClimber), then watches
sim/ground_truth and stair_climber/state. The simulator's ground truth is the judge.
Exit code: 0 when the robot reached the top (steps_climbed >= steps; with steps = 0,
the climber's DONE), 1 if it tipped over, the climber faulted or declared the top too
early, 2 on timeout, 3 if the graph never came up. With ``direction: down`` the climber is
engaged to descend (the world starts the robot on the top landing, facing down) and the
mission succeeds at the bottom (steps_descended >= steps, or the climber's DONE with
steps = 0). ``direction: up_and_down`` climbs, waits for the climber's DONE at the top (the
robot stopped, the front part moved to its after-top posture), turns the robot around in
place on the top landing (stair_climber/turn_around: the front part must lead going down),
then descends: each leg is judged from the ground truth and the result file lists them.
After a fault the robot is watched for ``fault_watch`` more seconds: a failed climb must end
stopped and upright, and one that falls after the fault is reported as tipped over.
``settle``, ``timeout`` (per leg) and ``fault_watch`` are simulated seconds read from the
ground truth's own stamps (the judge's clock: no /clock needed). With ``result_file`` set,
the verdict is also written there as JSON (outcome, steps, time, reason, legs): what
``evaluate_climber --simulator graph`` reads.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from std_srvs.srv import Trigger

from b2p2_control.dds_teardown import exit_status
from b2p2_control.node_runtime import close_node, init_ros, node_arguments, stop_on_signals
from b2p2_control.parameters import ParameterTable, declare_table, load_table
from b2p2_core.signal_flag import SignalFlag
from b2p2_msgs.msg import ClimberState, GroundTruth
from b2p2_msgs.srv import EngageClimber

POLL_PERIOD = 0.2  # s (wall) between two looks at the climb once engaged


PARAMETERS: ParameterTable = load_table("b2p2_control", "climb_mission")
#: outcomes of a mission (the ``outcome`` of the result file) and their exit codes
OUTCOMES = {"top": 0, "bottom": 0, "turned": 0, "tipped": 1, "fault": 1, "early_done": 1, "timeout": 2, "no_graph": 3}


#: the legs of each mission (``direction``): a climb, a descent from the top landing, or both
#: with half a turn in place on the top landing between them (the front part leads down)
LEGS = {"up": ("up",), "down": ("down",), "up_and_down": ("up", "turn", "down")}


class MissionStopped(Exception):
    """SIGINT / SIGTERM during the mission."""


class ClimbMission(Node):
    """Engage, then watch until the top, a tip-over, a fault or the timeout."""

    def __init__(self, stop: SignalFlag | None = None) -> None:
        super().__init__("climb_mission")
        self.stop = stop or SignalFlag()  # set by the signal handlers (main)
        p = declare_table(self, PARAMETERS, read_only=False)
        self.settle = float(p["settle"])
        self.fault_watch = float(p["fault_watch"])
        self.result_file = str(p["result_file"])
        self.steps = int(p["steps"])
        self.direction = str(p["direction"])
        if self.direction not in LEGS:
            raise ValueError(f"direction must be one of {', '.join(LEGS)}, got {self.direction!r}")
        self.down = self.direction == "down"  # the leg under way goes down
        self.timeout = float(p["timeout"])
        self.startup_timeout = float(p["startup_timeout"])
        self.truth: GroundTruth | None = None
        self.state: ClimberState | None = None
        self._state_seen = None  # while set: states it rejects are the previous leg's, ignored
        self._truth_sub = self.create_subscription(GroundTruth, "sim/ground_truth", self._on_truth, 1)
        self._state_sub = self.create_subscription(ClimberState, "stair_climber/state", self._on_state, 1)
        self.engage = self.create_client(EngageClimber, "stair_climber/engage")
        self.turn = self.create_client(Trigger, "stair_climber/turn_around")
        self.legs: list[dict] = []  # one per leg done: leg, outcome, message, simulated s
        self.result: int | None = None
        self.executor_: object | None = None
        self.truth_wall = 0.0
        self.last_steps = -1
        self.engaged_at = float("nan")  # s, simulated time of the engagement
        self.max_pitch = 0.0  # rad, largest nose-up chassis inclination seen while watching (0.2 s samples)
        self.max_nose_down = 0.0  # rad, largest nose-down chassis inclination seen while watching
        self.max_yaw = 0.0  # rad, largest |yaw| off the stair's axis (odom x) while watching
        self.start_y = float("nan")  # m, lateral position at the engagement
        self.max_offset = 0.0  # m, largest |lateral drift| from there while watching

    def _on_truth(self, msg: GroundTruth) -> None:
        self.truth = msg
        self.truth_wall = time.monotonic()

    def sim_now(self) -> float:
        """Simulated time of the newest ground truth, s (0 before the first)."""
        t = self.truth
        return 0.0 if t is None else t.header.stamp.sec + t.header.stamp.nanosec * 1e-9

    def _on_state(self, msg: ClimberState) -> None:
        if self._state_seen is None or self._state_seen(msg):
            self._state_seen = None
            self.state = msg

    def _check_stop(self) -> None:
        if self.stop.is_set():
            raise MissionStopped

    def _poll(self) -> None:
        """Watching the climb: every POLL_PERIOD s (wall) take the newest ground truth and
        climber state. The executor is no longer spun, so the 50 Hz ground truth wakes
        nothing in between (the subscriptions keep the last sample only); the tip-over is
        latched in the ground truth and DONE / FAULT persist, so nothing is missed."""
        time.sleep(POLL_PERIOD)  # the judge's period
        self._check_stop()
        for sub, on_msg in ((self._truth_sub, self._on_truth), (self._state_sub, self._on_state)):
            newest = None
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, False)) is not None:
                    newest = taken[0]
            if newest is not None:
                on_msg(newest)

    def run(self) -> int:
        """Engage and watch; the exit code of the outcome (the result file written first)."""
        outcome, message = self._mission()
        log = self.get_logger().info if OUTCOMES[outcome] == 0 else self.get_logger().error
        log(message)
        if self.result_file:
            self._write_result(outcome, message)
        return OUTCOMES[outcome]

    def _write_result(self, outcome: str, message: str) -> None:
        t = self.truth
        result = {"outcome": outcome, "message": message, "steps": self.steps, "direction": self.direction,
                  "steps_climbed": int(t.steps_climbed) if t is not None else 0,
                  "steps_descended": int(t.steps_descended) if t is not None else 0,
                  "max_nose_down_deg": round(math.degrees(self.max_nose_down), 2),
                  "tipped_over": bool(t.tipped_over) if t is not None else False,
                  "time": None if math.isnan(self.engaged_at) else round(self.sim_now() - self.engaged_at, 3),
                  "max_pitch_deg": round(math.degrees(self.max_pitch), 2),
                  "max_yaw_deg": round(math.degrees(self.max_yaw), 2), "max_offset": round(self.max_offset, 4),
                  "climber_state": int(self.state.state) if self.state is not None else None,
                  "climber_reason": self.state.reason if self.state is not None else "",
                  "legs": self.legs}
        try:
            path = Path(self.result_file)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        except OSError as exc:
            self.get_logger().error(f"cannot write the result file {self.result_file}: {exc}")

    def _mission(self) -> tuple[str, str]:
        executor = self.executor_ = EventsExecutor()
        executor.add_node(self)
        def spin() -> None:
            self._check_stop()
            executor.spin_once(timeout_sec=0.05)

        t0 = time.monotonic()
        while not (self.engage.service_is_ready() and self.truth is not None):
            if time.monotonic() - t0 > self.startup_timeout:
                return "no_graph", "the stair climber or the simulator never came up"
            spin()
        # Give every node time to see fresh sensor data before engaging.
        settle_from = self.sim_now()
        while self.sim_now() - settle_from < self.settle:
            if time.monotonic() - t0 > self.startup_timeout:
                return "no_graph", "simulated time never advanced"
            spin()
        legs = LEGS[self.direction]
        for k, leg in enumerate(legs):
            last = k == len(legs) - 1
            leg_start = self.sim_now()
            outcome, message = (self._turn(spin) if leg == "turn" else
                                self._climb(leg == "down", not last, spin, first=k == 0))
            self.legs.append({"leg": leg, "outcome": outcome, "message": message,
                              "time": round(self.sim_now() - leg_start, 3)})
            if OUTCOMES[outcome] != 0 or last:
                if len(legs) > 1 and OUTCOMES[outcome] == 0:
                    message = "; ".join(f"{g['leg']}: {g['message']}" for g in self.legs)
                elif len(legs) > 1:
                    message = f"{leg} (leg {k + 1}/{len(legs)}): {message}"
                return outcome, message
        raise AssertionError("unreachable")

    def _call(self, client, make_request, what: str, budget: float, spin) -> tuple[object | None, str]:
        """Call ``client`` once a second until it accepts or ``budget`` s (wall) are over: the
        climber refuses while its inputs are not yet fresh (drivers starting) or a posture is
        under way. (the accepting reply or None, its message or the last refusal)."""
        t0 = time.monotonic()
        last_try = -1.0
        while True:
            if time.monotonic() - last_try >= 1.0:
                last_try = time.monotonic()
                future = client.call_async(make_request())
                call_deadline = time.monotonic() + 10.0
                while not future.done() and time.monotonic() < call_deadline:
                    spin()
                reply = future.result() if future.done() else None
                if reply is not None and reply.success:
                    self.get_logger().info(f"{what}: {reply.message}")
                    return reply, reply.message
                why = reply.message if reply else "no reply"
                if time.monotonic() - t0 > budget:
                    return None, f"{what} refused: {why}"
                self.get_logger().info(f"{what} refused for now ({why}); asking again", throttle_duration_sec=5.0)
            spin()

    def _fresh_state(self, seen) -> None:
        """Forget the climber's state until one that ``seen(state)`` accepts comes (the state
        of the previous leg, DONE, must not end this one)."""
        self.state = None
        self._state_seen = seen

    def _climb(self, down: bool, then_stop: bool, spin, first: bool = True) -> tuple[str, str]:
        """Engage the climber up (or down) and watch until the top (bottom) by the ground truth;
        with ``then_stop``, on until the climber's own DONE (the robot stopped there)."""
        self.down = down
        direction = EngageClimber.Request.DIRECTION_DOWN if down else EngageClimber.Request.DIRECTION_UP
        reply, why = self._call(self.engage, lambda: EngageClimber.Request(engage=True, source="climb_mission",
                                                                           direction=direction),
                                "climber engaged" + (" to descend" if down else ""), self.startup_timeout, spin)
        if reply is None:
            # the first engagement waits for the graph; a later one refused is the climb's failure
            return ("no_graph" if first else "fault"), why
        if math.isnan(self.engaged_at):
            self.engaged_at = self.sim_now()
        # the climber's states stamped after its answer are of this engagement (a FAULT at once included)
        answered = _seconds(reply.stamp)
        self._fresh_state(lambda st: st.engaged or _seconds(st.header.stamp) > answered)
        self.start_y = math.nan
        self.last_steps = -1
        start = self.sim_now()
        verb, goal = ("descended", "bottom") if down else ("climbed", "top")
        reached = False
        while True:
            self._poll()
            if time.monotonic() - self.truth_wall > 10.0:
                # The judge is gone (simulator killed or hung): sim time no longer advances.
                return "no_graph", "no sim/ground_truth for 10 s (wall): the simulator is gone"
            t = self.truth
            if t is not None:
                self._track_pose(t)
            done_steps = (t.steps_descended if down else t.steps_climbed) if t is not None else 0
            if t is not None and done_steps != self.last_steps:
                self.last_steps = done_steps
                self.get_logger().info(f"steps {verb}: {done_steps}/{self.steps or '?'}")
            if t is not None and t.tipped_over:
                return "tipped", f"the robot tipped over after {done_steps}/{self.steps or '?'} steps {verb}"
            st = self.state
            if st is not None and st.state == ClimberState.STATE_FAULT:
                return self._after_fault(f"climber fault: {st.reason}")
            if self.steps and t is not None and done_steps >= self.steps:
                if not then_stop:
                    return goal, f"the robot reached the {goal} ({done_steps} steps)"
                reached = True
            if st is not None and st.state == ClimberState.STATE_DONE:
                if not self.steps or reached:
                    return goal, f"the robot reached the {goal} ({done_steps} steps), the climber says DONE"
                # The ground truth is the judge: a climber that stops early has failed.
                return "early_done", f"the climber declared the {goal} after {done_steps}/{self.steps} steps"
            if self.sim_now() - start > self.timeout:
                return "timeout", f"timeout: {self.last_steps} steps in {self.timeout:.0f} s"

    def _turn(self, spin) -> tuple[str, str]:
        """Half a turn in place on the landing (stair_climber/turn_around), watched to its end."""
        reply, why = self._call(self.turn, Trigger.Request, "turn around", 60.0, spin)
        if reply is None:
            return "fault", why
        # the turn's own states: TURNING, or its end (however soon it came)
        self._fresh_state(lambda st: st.state == ClimberState.STATE_TURNING
                          or st.reason.startswith(("turned around", "turn stopped", "turn cancelled")))
        start = self.sim_now()
        while True:
            self._poll()
            if time.monotonic() - self.truth_wall > 10.0:
                return "no_graph", "no sim/ground_truth for 10 s (wall): the simulator is gone"
            t = self.truth
            if t is not None and t.tipped_over:
                return "tipped", "the robot tipped over turning around"
            st = self.state
            if st is not None and st.state == ClimberState.STATE_FAULT:
                return self._after_fault(f"turn fault: {st.reason}")
            if st is not None and st.state == ClimberState.STATE_DONE:
                return "turned", st.reason
            if self.sim_now() - start > self.timeout:
                return "timeout", f"timeout: not turned around in {self.timeout:.0f} s"

    def _track_pose(self, t: GroundTruth) -> None:
        """Peak pitch, |yaw| and lateral drift of the robot since the engagement."""
        q = t.pose.orientation
        self.max_pitch = max(self.max_pitch, -_pitch(q))
        self.max_nose_down = max(self.max_nose_down, _pitch(q))
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        yaw -= math.pi if self.down else 0.0  # off the stair's axis, facing up it or down it
        self.max_yaw = max(self.max_yaw, abs(math.atan2(math.sin(yaw), math.cos(yaw))))
        if math.isnan(self.start_y):
            self.start_y = t.pose.position.y
        self.max_offset = max(self.max_offset, abs(t.pose.position.y - self.start_y))

    def _after_fault(self, why: str) -> tuple[str, str]:
        """The climber has stopped the robot: watch it for ``fault_watch`` s. Does it stay up?"""
        until = self.sim_now() + self.fault_watch
        while self.sim_now() < until:
            self._poll()
            if time.monotonic() - self.truth_wall > 10.0:
                break
            t = self.truth
            if t is not None and t.tipped_over:
                return "tipped", f"{why}; then the robot tipped over"
        return "fault", f"{why}; stopped upright"


def _seconds(stamp) -> float:
    """A builtin_interfaces/Time in s."""
    return stamp.sec + stamp.nanosec * 1e-9


def _pitch(q) -> float:
    """REP 103 pitch (rad) of a geometry_msgs/Quaternion (nose down > 0)."""
    n = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w) or 1.0
    return math.asin(max(-1.0, min(1.0, 2.0 * (q.w * q.y - q.z * q.x) / (n * n))))


def main(argv: list[str] | None = None) -> int:
    _, full = node_arguments("climb_mission", __doc__, argv, parameters=PARAMETERS)
    stop = SignalFlag()
    stop_on_signals(stop)  # SIGINT / SIGTERM: the mission loop ends (130), then the node closes as run_node's
    init_ros(full)
    node = ClimbMission(stop)
    try:
        code = node.run()
    except (MissionStopped, ExternalShutdownException):
        code = 130
    finally:
        close_node(node, node.executor_)
    return exit_status(code)

if __name__ == "__main__":
    sys.exit(main())
