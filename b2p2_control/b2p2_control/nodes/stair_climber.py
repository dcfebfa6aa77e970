"""`ros2 run b2p2_control stair_climber`: the autonomous stair climber (thesis chapter 5).

Subscribes ir/distance (sensor_msgs/Range, REP 117: -inf too close, +inf nothing in range,
NaN invalid), imu/chassis and imu/front (sensor_msgs/Imu, REP 103/145 orientation;
inclination = -pitch, nose up > 0), joint_states (front_joint theta, elongation_joint l,
and the left/right track joints, rad of the drive pulley: times the pulley radius of the
robot YAML, the belt travel of each track), ir/lateral_left and ir/lateral_right
(sensor_msgs/Range: the walls of the stairwell, thesis 5.7), ir/front_0..3 (the stall
detector watches the nearest: on a steep stair ir/distance, from the nose, reads -inf
for most of the climb) and front_part/command (to
detect an operator override). While engaged it publishes, at ``rate_hz``,
front_part/command (relaxed mode, theta = the network's output, l = the relaxed-mode
elongation) and cmd_vel (forward speed; angular.z keeps the heading square to the stair:
b2p2_core.climbing.heading).
Service stair_climber/engage (b2p2_msgs/srv/EngageClimber: direction up, or down from a
top landing facing down); service stair_climber/turn_around (std_srvs/Trigger): half a turn
in place on the landing between a climb and its descent (b2p2_core.climbing.turn; cmd_vel
angular.z from the track odometry, state TURNING, then DONE or FAULT); state on stair_climber/state
(b2p2_msgs/ClimberState) every tick; once a second (of ticks) /diagnostics with the climb's
evidence (height estimate, odometry, level travel with nothing ahead). Disengages (and
sends one zero cmd_vel) on stale or invalid sensors, inclination beyond the tip-over margin,
operator override, a stall, a top it cannot confirm within ``top_timeout``, or at the top
(DONE, on its own evidence only: see b2p2_core.climbing.controller). The network weights:
parameter ``weights_file`` (default: the shipped b2p2_control/config/climber_weights.yaml);
going down, ``descent_policy`` picks the hand posture or the descent network of
``descent_weights_file`` (default: the shipped b2p2_control/config/descent_weights.yaml).
Config: b2p2_control/config/stair_climber.yaml.
"""

from __future__ import annotations

import math
import sys
import threading

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState, Range
from std_srvs.srv import Trigger

from b2p2_control.control_clock import create_periodic
from b2p2_control.node_runtime import node_main
from b2p2_control.parameters import ParameterTable, declare_table, load_table
from b2p2_control.polled_inputs import PolledInputs
from b2p2_control.posture_mover import PostureMover
from b2p2_core.climbing.artifact import default_descent_weights_path, default_weights_path, load_weights
from b2p2_core.climbing.controller import DONE, ClimberConfig, ClimberCore
from b2p2_core.climbing.heading import HeadingConfig
from b2p2_core.climbing.network import NetworkPolicy, hand_policy
from b2p2_core.climbing.turn import TurnAround, TurnConfig
from b2p2_core.postures import load_postures
from b2p2_core.robot import load_robot
from b2p2_msgs.msg import ClimberState, FrontPartCommand
from b2p2_msgs.srv import EngageClimber

PARAMETERS: ParameterTable = load_table("b2p2_control", "stair_climber")


def _unit(q) -> tuple[float, float, float, float] | None:
    """(x, y, z, w) of a geometry_msgs/Quaternion normalised; None if non-finite or zero."""
    x, y, z, w = q.x, q.y, q.z, q.w
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(n) or n < 1e-9:
        return None
    return x / n, y / n, z / n, w / n


def _roll(q) -> float:
    """REP 103 roll (rad) of a geometry_msgs/Quaternion; NaN for a non-finite or zero quaternion."""
    u = _unit(q)
    if u is None:
        return math.nan
    x, y, z, w = u
    return math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))


def _pitch(q) -> float:
    """REP 103 pitch (rad) of a geometry_msgs/Quaternion; NaN for a non-finite or zero quaternion."""
    u = _unit(q)
    if u is None:
        return math.nan
    x, y, z, w = u
    return math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))


class StairClimberNode(Node):
    """The climber's ROS shell: sensors in, b2p2_core.climbing.controller.ClimberCore, commands out."""

    def __init__(self) -> None:
        super().__init__("stair_climber")
        declare_table(self, PARAMETERS)
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        wpath = g("weights_file") or str(default_weights_path())
        w, spec, doc = load_weights(wpath)
        policy = str(g("policy"))
        if policy not in ("network", "hand"):
            raise ValueError("policy must be 'network' or 'hand'")
        self.controller_name = (f"{doc.get('name', '?')} {doc.get('version', '?')}" if policy == "network"
                                else "hand-written policy")
        ref = str(g("distance_reference"))
        if ref not in ("nose", "sensor"):
            raise ValueError("distance_reference must be 'nose' or 'sensor'")
        if g("forward_speed") > 0 and g("top_timeout") <= g("done_distance") / g("forward_speed"):
            raise ValueError("top_timeout must exceed done_distance / forward_speed (the time the top's "
                             "confirmation takes), or every top ends in a fault")
        robot = load_robot()
        heading = HeadingConfig.for_robot(robot, psi_gain=g("heading_psi_gain"),
                                          offset_gain=g("heading_offset_gain"), roll_gain=g("heading_roll_gain"),
                                          max_turn_rate=g("max_turn_rate"))
        cfg = ClimberConfig(forward_speed=g("forward_speed"), sensor_timeout=g("sensor_timeout"),
                            invalid_timeout=g("invalid_timeout"),
                            max_inclination=math.radians(g("max_inclination_deg")), ir_max=g("ir_max"),
                            distance_reference=ref, done_distance=g("done_distance"),
                            done_inclination=math.radians(g("done_inclination_deg")),
                            min_climb_height=g("min_climb_height"), top_timeout=g("top_timeout"),
                            stall_time=g("stall_time"), stall_band=math.radians(g("stall_band_deg")),
                            stall_distance=g("stall_distance"), heading=heading,
                            descent_speed=g("descent_speed"), descent_done_distance=g("descent_done_distance"),
                            descent_edge_distance=g("descent_edge_distance"))
        descent = str(g("descent_policy"))
        if descent not in ("network", "hand"):
            raise ValueError("descent_policy must be 'network' or 'hand'")
        descent_posture = None
        if descent == "network":
            dpath = g("descent_weights_file") or str(default_descent_weights_path())
            dw, dspec, ddoc = load_weights(dpath)
            descent_posture = NetworkPolicy(dw, dspec)
            self.controller_name += f"; descent {ddoc.get('name', '?')} {ddoc.get('version', '?')}"
        self.core = ClimberCore(w, spec, cfg, posture=hand_policy if policy == "hand" else None,
                                descent_posture=descent_posture)
        postures = load_postures(g("postures_file") or None)
        self.posture_after_top = str(g("posture_after_top"))
        if self.posture_after_top and self.posture_after_top not in postures:
            raise ValueError(f"posture_after_top {self.posture_after_top!r} is not a posture of the postures file "
                             f"(known: {', '.join(sorted(postures))})")
        self._joints_measured: tuple[float, float] | None = None  # (theta rad, l m), newest finite pair
        self.turn = TurnAround(robot.track_gauge, TurnConfig(
            rate=g("turn_rate"), odometry_ratio=g("turn_odometry_ratio"),
            max_tilt=math.radians(g("turn_max_tilt_deg")), sensor_timeout=g("sensor_timeout")))
        self._turn_end: tuple[int, str] | None = None  # (state, reason) of the last turn, until the next engage
        self.track_joints = {robot.left_track_joint: 0, robot.right_track_joint: 1}
        self.pulley_radius = float(robot.pulley_radius)  # m: drive-pulley rad -> belt travel
        self.diag_every = max(1, int(round(g("rate_hz"))))  # ticks between two /diagnostics
        self.ticks = 0
        self._lock = threading.Lock()
        self.pub_cmd = self.create_publisher(FrontPartCommand, "front_part/command", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_vel = self.create_publisher(Twist, "cmd_vel", 10)
        self.pub_state = self.create_publisher(ClimberState, "stair_climber/state", 10)
        self._out_cmd = FrontPartCommand(mode=FrontPartCommand.MODE_RELAXED,
                                         command_type=FrontPartCommand.COMMAND_POSITION,
                                         theta_rate=0.0, elongation_rate=0.0, source="stair_climber")
        self._out_vel = Twist()
        self._out_state = ClimberState(controller=self.controller_name)
        grp = MutuallyExclusiveCallbackGroup()
        # Sensors come at up to 100 Hz, the controller reads them at rate_hz: each tick takes
        # the newest message of each topic (b2p2_control.polled_inputs), not one callback each.
        self.polled = PolledInputs(self)
        self.inputs = [(self.polled.topic(t, topic, qos_profile_sensor_data, self._now), handler)
                       for t, topic, handler in ((Range, "ir/distance", self._on_range),
                                                 (Imu, "imu/chassis", self._on_chassis),
                                                 (Imu, "imu/front", self._on_front),
                                                 (JointState, "joint_states", self._on_joints),
                                                 (Range, "ir/lateral_left", self._on_lateral_left),
                                                 (Range, "ir/lateral_right", self._on_lateral_right),
                                                 *((Range, f"ir/front_{k}", self._front_handler(k)) for k in range(4)))]
        self._lateral = [math.nan, math.nan]  # m, newest left and right lateral ranges
        self._front = [math.nan] * 4  # m, newest ranges of the four front sensors (IR support)
        self.create_subscription(FrontPartCommand, "front_part/command", self._on_command, 10, callback_group=grp)
        self.create_service(EngageClimber, "stair_climber/engage", self._on_engage, callback_group=grp)
        self.create_service(Trigger, "stair_climber/turn_around", self._on_turn, callback_group=grp)
        # its commands are the climber's own (not an override): source "stair_climber posture:<name>"
        self.postures = PostureMover(self, self.pub_cmd.publish, postures, lambda: self._joints_measured,
                                     None, source_prefix="stair_climber posture:")
        # simulated time: ticks from /clock updates (rclpy's events executor stalls ROS-time timers)
        self._timer = create_periodic(self, 1.0 / g("rate_hz"), self._tick)
        self.get_logger().info(f"stair climber ready: {self.controller_name} ({wpath}), {g('rate_hz'):.0f} Hz")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _take_inputs(self) -> None:
        """Feed the core the newest sample of each sensor topic that came since the last tick."""
        for polled, handler in self.inputs:
            got = polled.take_newest()
            if got is not None:
                handler(*got)

    def destroy_node(self) -> None:
        self.postures.close()
        self.polled.destroy()
        super().destroy_node()

    def _on_range(self, msg, now: float) -> None:
        self.core.on_distance(float(msg.range), now)

    def _on_chassis(self, msg, now: float) -> None:
        incl, roll = -_pitch(msg.orientation), _roll(msg.orientation)
        self.core.on_chassis(incl, now, roll)
        self.turn.on_chassis(incl, roll, now)

    def _front_handler(self, k: int):
        def on_front_range(msg, now: float) -> None:
            self._front[k] = float(msg.range)
            self.core.on_front_ranges(self._front, now)
        return on_front_range

    def _on_lateral_left(self, msg, now: float) -> None:
        self._lateral[0] = float(msg.range)
        self.core.on_lateral(self._lateral[0], self._lateral[1], now)

    def _on_lateral_right(self, msg, now: float) -> None:
        self._lateral[1] = float(msg.range)
        self.core.on_lateral(self._lateral[0], self._lateral[1], now)

    def _on_front(self, msg, now: float) -> None:
        self.core.on_front(-_pitch(msg.orientation), now)

    def _on_joints(self, msg, now: float) -> None:
        th = el = None
        track: list[float | None] = [None, None]  # m of belt travel, left and right
        for i, n in enumerate(msg.name):
            if i < len(msg.position):
                if n == "front_joint":
                    th = float(msg.position[i])
                elif n == "elongation_joint":
                    el = float(msg.position[i])
                elif n in self.track_joints:
                    track[self.track_joints[n]] = float(msg.position[i]) * self.pulley_radius
        self.core.on_joints(th, el, now)
        self.core.on_tracks(track[0], track[1], now)
        if track[0] is not None and track[1] is not None:
            self.turn.on_tracks(track[0], track[1], now)
        if th is not None and el is not None and math.isfinite(th) and math.isfinite(el):
            self._joints_measured = (th, el)

    def _on_command(self, msg) -> None:
        if msg.source != "stair_climber" and not msg.source.startswith(self.postures.source_prefix):
            with self._lock:
                was = self.core.engaged or self.turn.turning
                self.core.on_foreign_command(msg.source, self._now())
                if self.turn.turning:
                    self.turn.cancel(f"operator override by '{msg.source}'")
                    self._turn_end = (ClimberState.STATE_FAULT, self.turn.reason)
            if was and not (self.core.engaged or self.turn.turning):
                self.get_logger().warning(self._turn_end[1] if self._turn_end else self.core.reason)
                self._stop()

    def _on_engage(self, req, resp):
        with self._lock:
            self._take_inputs()  # decide on the newest samples, not those of the last tick
            now = self._now()
            directions = (EngageClimber.Request.DIRECTION_UP, EngageClimber.Request.DIRECTION_DOWN)
            if req.engage and now <= 0.0:
                # simulated time (use_sim_time) with no /clock seen yet: every input would look
                # fresh at t = 0 and stale at the first clock message (a FAULT just after engaging)
                ok, why = False, "refused: no time yet (use_sim_time and no /clock received)"
            elif req.engage and req.direction not in directions:
                ok, why = False, (f"refused: unknown direction {req.direction} (DIRECTION_UP = 0, "
                                  "DIRECTION_DOWN = 1)")
            elif req.engage and self.turn.turning:
                ok, why = False, "refused: turning around"
            elif not req.engage and self.turn.turning:
                self.turn.cancel(f"disengaged by {req.source or 'request'}")
                self._turn_end = (ClimberState.STATE_DISENGAGED, self.turn.reason)
                ok, why = True, self.turn.reason
            else:
                if req.engage:
                    self.postures.cancel("the climber is engaged")
                    self._turn_end = None
                ok, why = self.core.request(bool(req.engage), str(req.source), now,
                                            descend=req.direction == EngageClimber.Request.DIRECTION_DOWN)
            resp.success, resp.message, resp.state = ok, why, self.core.state
            resp.stamp = self.get_clock().now().to_msg()
        text = f"engage={req.engage} from '{req.source}': {why}"
        if ok:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        if ok and not req.engage:
            self._stop()
        return resp

    def _on_turn(self, req, resp):
        """Half a turn in place (the climber disengaged, no posture under way)."""
        with self._lock:
            self._take_inputs()
            now = self._now()
            if now <= 0.0:
                ok, why = False, "refused: no time yet (use_sim_time and no /clock received)"
            elif self.core.engaged:
                ok, why = False, "refused: the climber is engaged"
            elif self.postures.name:
                ok, why = False, f"refused: posture {self.postures.name} under way"
            else:
                ok, why = self.turn.start(now)
                if ok:
                    self._turn_end = None
            resp.success, resp.message = ok, why
        # one call site per severity: rclpy refuses a severity change at the same call site
        if ok:
            self.get_logger().info(f"turn around: {why}")
        else:
            self.get_logger().warning(f"turn around: {why}")
        return resp

    def _stop(self) -> None:
        self.pub_vel.publish(Twist())

    def _tick(self) -> None:
        with self._lock:
            self._take_inputs()
            was = self.core.engaged
            now = self._now()
            out = self.core.step(now)
            turning = self.turn.turning
            turn = self.turn.step(now)
        if turning:
            v = self._out_vel
            v.linear.x, v.angular.z = turn.linear, turn.angular
            self.pub_vel.publish(v)
            if not turn.turning:
                self._turn_end = (ClimberState.STATE_DONE if turn.done else ClimberState.STATE_FAULT, turn.reason)
                if turn.done:
                    self.get_logger().info(turn.reason)
                else:
                    self.get_logger().warning(turn.reason)
        if was and not out.engaged:
            self.get_logger().warning(f"disengaged: {out.reason}")
            if out.state == DONE and self.posture_after_top:
                why = self.postures.start(self.posture_after_top)
                if why:
                    self.get_logger().warning(f"posture {self.posture_after_top}: {why}")
        if out.stop:
            self._stop()
        # a tick's messages are built once and refilled (publish serialises at once)
        if out.publish_command:
            c = self._out_cmd
            c.header.stamp = self.get_clock().now().to_msg()
            c.theta, c.elongation = out.theta, out.elongation
            self.pub_cmd.publish(c)
            v = self._out_vel
            v.linear.x, v.angular.z = out.speed, out.turn_rate
            self.pub_vel.publish(v)
        s = self._out_state
        s.header.stamp = self.get_clock().now().to_msg()
        s.state, s.engaged, s.reason = out.state, out.engaged, out.reason
        if self.turn.turning:
            s.state, s.reason = ClimberState.STATE_TURNING, turn.reason
        elif self._turn_end is not None and not out.engaged:
            s.state, s.reason = self._turn_end
        s.descending = self.core.descending
        s.distance_input = out.distance_input
        s.inclination_input = out.inclination_input
        s.theta_command = out.theta
        s.forward_speed = out.speed
        s.steps_climbed = out.steps_climbed
        self.pub_state.publish(s)
        self.ticks += 1
        if (self.ticks - 1) % self.diag_every == 0:
            self._diagnose(out)

    def _diagnose(self, out) -> None:
        """/diagnostics: the state and the climb's evidence (ClimberState has no field for it)."""
        D = DiagnosticStatus
        with self._lock:
            counters = dict(self.core.counters)
        st = D(name="stair_climber: climb", hardware_id="stair_climber")
        st.level = D.ERROR if out.state == ClimberState.STATE_FAULT else D.OK
        st.message = out.reason
        values = {"state": str(out.state), "engaged": str(out.engaged),
                  "height_estimate_m": f"{out.height:.3f}", "odometry_m": f"{out.odometry:.3f}",
                  "level_clear_travel_m": f"{out.top_travel:.3f}", "mass_transfers": str(out.steps_climbed),
                  "heading_rad": f"{out.heading:.4f}", "lateral_offset_m": f"{out.lateral_offset:.3f}",
                  "walls_seen": str(self.core.heading.estimator.walls),
                  **{k: str(v) for k, v in self.core.heading.estimator.counters.items()},
                  **{k: str(v) for k, v in counters.items()}}
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self.pub_diag.publish(arr)


main = node_main("stair_climber", __doc__, StairClimberNode, parameters=PARAMETERS)


if __name__ == "__main__":
    sys.exit(main())
