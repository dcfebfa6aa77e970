"""The track-tension servo of B2P2 (thesis §3.1.1.3, Fig. 3.5) as a pure, steppable class.

Inputs: the operator commands C_θ and C_l (positions or rates), the switch S (tensioned /
relaxed), a body twist for the tracks, the measured θ and l, an emergency stop. Output,
once per tick: position set-points for the front-part motor (θ) and the lead-screw motor
(l), belt speeds for the two tracks, and the state (mode, limits, watchdog).

The law, per tick of period dt:

1. C_θ is saturated to the joint range (tensioned mode: also to the θ range where
   f(θ) stays within the lead-screw travel); rate commands are integrated from the
   current set-point (no wind-up).
2. Tensioned (S = 1): l follows f(θ) (3.2). θ moves at most θ̇_max·dt per tick and is
   slowed so that l = f(θ) can follow at most l̇_max·dt per tick (synchronised). After a
   switch from relaxed mode, θ is held while l is brought onto f(θ) at l̇_max (bumpless
   re-tensioning).
   Relaxed (S = 2): C_l is clamped into the feasible band for the current θ; θ and l
   move on a straight line in (θ, l), both rates scaled by one factor (coordinated).
3. The guarantee. The reachable box B is the bounding box of the latest measured posture
   (taken at t_m) and of every set-point that may have been in force at the motors since
   t_m: all those issued from t_m − ``feedback_latency`` on, plus the newest older one,
   however long ago t_m is and however many ticks have passed since (a hold adds no point:
   a held motor stops where it is). The new set-point is accepted only if box(B ∪ {new})
   lies inside [θ range] × [l travel] with the perimeter within [L_min + margin,
   L_max − margin]. The largest admissible fraction of the step is found by bisection
   (admissibility is monotone in the fraction: the box only grows); staying put is always
   admissible, so with stale feedback the servo stops moving once the box fills the band.
   If each motor moves monotonically towards its set-point (no overshoot; any speed, any
   lag, each joint independently; A1) and feedback age + command transport fit in
   ``feedback_latency`` (A2), the posture never leaves the box, whatever the time between
   ticks, and the perimeter is monotone in l and in |θ| (see b2p2_core.tension), so its bounds
   over a box are exact: the perimeter stays in [L_min, L_max] along the executed motion,
   between samples too. Measurement noise and model error must fit in ``margin`` (A3).
   The box and the admissibility test are in :mod:`.guarantee`.
4. Watchdog: no joint feedback, or a latest sample older than ``joint_timeout`` → all four
   motors hold; a silent front-part command stream → the two front motors hold; a silent
   cmd_vel → the tracks hold; the emergency stop disables all four. On recovery the set-
   points restart from the measured posture (bumpless), the box still holding every set-
   point that may have been in force since that measurement was taken.

No ROS in here: times are plain floats in seconds from one monotonic clock (any: wall or
simulated), the same for step(), the inputs and ``measured_at``.
"""

from __future__ import annotations

import math

from .. import tension
from ..drive import TrackSpeeds, limit_acceleration, twist_to_tracks
from ..robot import Robot
from .config import (
    COMMAND_POSITION,
    COMMAND_RATE,
    LIMIT_ELONGATION_LOWER,
    LIMIT_ELONGATION_RATE,
    LIMIT_ELONGATION_UPPER,
    LIMIT_THETA_LOWER,
    LIMIT_THETA_RATE,
    LIMIT_THETA_UPPER,
    LIMIT_TRACK_MAX,
    LIMIT_TRACK_MIN,
    MODE_KEEP,
    MODE_RELAXED,
    MODE_TENSIONED,
    MOTOR_DISABLED,
    MOTOR_HOLD,
    MOTOR_POSITION,
    MOTOR_VELOCITY,
    TARGET_INSET,
    FrontPartInput,
    MotorOutput,
    ServoConfig,
    ServoState,
)
from .guarantee import Guarantee, Reach

#: What the servo counts (its diagnostics), each from 0 at construction.
COUNTERS = ("ticks", "rejected_commands", "rejected_feedback", "out_of_order_feedback", "rejected_twists",
            "violations", "recoveries", "holds")


class TensionServo(Guarantee):
    """Fig. 3.5 as a steppable object: feed inputs, call :meth:`step` once per period."""

    def __init__(self, robot: Robot, config: ServoConfig | None = None) -> None:
        self.robot = robot
        self.config = (config or ServoConfig(max_track_speed=robot.max_track_speed)).validated(robot)
        self.counters: dict[str, int] = dict.fromkeys(COUNTERS, 0)
        self.mode = self.config.initial_mode
        self.command_type = COMMAND_POSITION
        self.theta_cmd = math.nan   # C_θ (NaN until the first command / the first feedback)
        self.l_cmd = math.nan       # C_l
        self.theta_rate_cmd = 0.0
        self.l_rate_cmd = 0.0
        self.sp_theta = math.nan
        self.sp_l = math.nan
        self.meas_theta = math.nan
        self.meas_l = math.nan
        self.t_feedback = -math.inf  # when the latest accepted joint sample was taken, s
        self.t_command = -math.inf
        self.t_twist = -math.inf
        self.twist = (0.0, 0.0)
        self.estop = False
        self.tracks = TrackSpeeds(0.0, 0.0)
        self._reach = Reach()
        self._front_held = True
        self._last_state: ServoState | None = None
        self.last_command_source = ""

    # ------------------------------------------------------------------ configuration
    def reconfigure(self, config: ServoConfig) -> None:
        """Replace the tuning (validated first); the set-points carry on bumplessly."""
        self.config = config.validated(self.robot)

    def tensioned_theta_bound(self) -> float:
        """|θ| allowed in tensioned mode: f(θ) inside the travel, minus the margin, rad."""
        return max(0.0, tension.tensioned_theta_limit(self.robot) - self.config.tensioned_theta_margin)

    # ------------------------------------------------------------------ inputs
    def command(self, cmd: FrontPartInput, now: float) -> bool:
        """Accept a FrontPartCommand; False (and a counter) for malformed input."""
        ok = (cmd.mode in (MODE_KEEP, MODE_TENSIONED, MODE_RELAXED)
              and cmd.command_type in (COMMAND_POSITION, COMMAND_RATE)
              and not math.isinf(cmd.theta) and not math.isinf(cmd.elongation))
        if ok and cmd.command_type == COMMAND_RATE:
            ok = math.isfinite(cmd.theta_rate) and math.isfinite(cmd.elongation_rate)
        if not ok:
            self.counters["rejected_commands"] += 1
            return False
        if cmd.mode != MODE_KEEP and cmd.mode != self.mode:
            self.mode = cmd.mode
            if self.mode == MODE_RELAXED and math.isfinite(self.sp_l):
                self.l_cmd = self.sp_l  # bumpless: relaxed mode starts where the l set-point is
        self.command_type = cmd.command_type
        if cmd.command_type == COMMAND_POSITION:
            if not math.isnan(cmd.theta):
                self.theta_cmd = cmd.theta
            if not math.isnan(cmd.elongation):
                self.l_cmd = cmd.elongation
            self.theta_rate_cmd = self.l_rate_cmd = 0.0
        else:
            self.theta_rate_cmd = cmd.theta_rate
            self.l_rate_cmd = cmd.elongation_rate
        self.t_command = now
        self.last_command_source = cmd.source
        return True

    def velocity(self, linear_x: float, angular_z: float, now: float) -> bool:
        """Accept a body twist (m/s, rad/s); False (and a counter) if not finite."""
        if not (math.isfinite(linear_x) and math.isfinite(angular_z)):
            self.counters["rejected_twists"] += 1
            return False
        self.twist = (linear_x, angular_z)
        self.t_twist = now
        return True

    def feedback(self, theta: float, elongation: float, now: float, measured_at: float = math.nan) -> bool:
        """Accept the measured θ (rad) and l (m), received at ``now`` (s).

        ``measured_at`` (s, same clock): when the sample was taken, if known (its stamp); the
        reachable box and the watchdog then count from it, so a sample that waited in a queue
        is treated as the old sample it is. Without it the sample counts as taken at ``now``,
        and its age must fit in ``feedback_latency`` (A2). Returns False (and a counter) if not
        finite, or if it was taken before the sample already held (out of order).
        """
        if not (math.isfinite(theta) and math.isfinite(elongation)):
            self.counters["rejected_feedback"] += 1
            return False
        taken = min(now, measured_at) if math.isfinite(measured_at) else now
        if taken < self.t_feedback:
            self.counters["out_of_order_feedback"] += 1
            return False
        self.meas_theta, self.meas_l = theta, elongation
        self.t_feedback = taken
        return True

    def emergency_stop(self, engaged: bool) -> None:
        """True: all four motors disabled until False."""
        self.estop = bool(engaged)

    # ------------------------------------------------------------------ the law
    def _goals(self, dt: float) -> tuple[float, int]:
        """Saturated θ goal and its limit bits."""
        lo, hi = self.theta_lim
        if self.mode == MODE_TENSIONED:
            b = self.tensioned_theta_bound()
            lo, hi = max(lo, -b), min(hi, b)
        goal, bits = self._saturated(self.sp_theta, self.theta_rate_cmd, self.theta_cmd, dt, (lo, hi),
                                     (LIMIT_THETA_LOWER, LIMIT_THETA_UPPER))
        if self.command_type == COMMAND_RATE:
            self.theta_cmd = goal
        return goal, bits

    def _elongation_goal(self, dt: float) -> tuple[float, int]:
        """Saturated l goal and its limit bits."""
        goal, bits = self._saturated(self.sp_l, self.l_rate_cmd, self.l_cmd, dt, self.l_lim,
                                     (LIMIT_ELONGATION_LOWER, LIMIT_ELONGATION_UPPER))
        if self.command_type == COMMAND_RATE:
            self.l_cmd = goal
        return goal, bits

    def _saturated(self, setpoint: float, rate_cmd: float, cmd: float, dt: float, limits: tuple[float, float],
                   limit_bits: tuple[int, int]) -> tuple[float, int]:
        """One joint's goal (the rate integrated from the set-point, or the position command) within limits."""
        if self.command_type == COMMAND_RATE:
            goal = setpoint + rate_cmd * dt
        else:
            goal = cmd if math.isfinite(cmd) else setpoint
        lo, hi = limits
        if goal < lo:
            return lo, limit_bits[0]
        if goal > hi:
            return hi, limit_bits[1]
        return goal, 0

    def _restart_from_measurement(self, now: float) -> None:
        """Bumpless restart after a hold: the set-points start at the (projected) measurement.

        The measurement may be older than the hold's arrival at the motors; the set-points
        kept in the reachable box still cover wherever they stopped in between.
        """
        self.sp_theta, self.sp_l = self._projected_measurement()
        if not math.isfinite(self.theta_cmd):
            self.theta_cmd = self.sp_theta
        if not math.isfinite(self.l_cmd):
            self.l_cmd = self.sp_l
        self._reach.push(now, self.sp_theta, self.sp_l)

    def _move(self, now: float) -> tuple[int, bool, float]:
        """One tick of the position law; returns (limit bits, retensioning, step fraction)."""
        cfg = self.config
        dt = cfg.period
        m_theta, m_l = self._projected_measurement()
        box = self._reach.box(m_theta, m_l)
        ok0, bits0 = self._box_ok(*box)
        if not ok0:
            # Outside the feasible set already (disturbance, start-up posture, model error):
            # forget the history, hold θ where it is measured and bring l back into the band,
            # aiming half a margin deeper so that normal operation resumes afterwards.
            self.counters["recoveries"] += 1
            self._reach.items.clear()
            lo_p, hi_p = self.perimeter_limits()
            half = 0.5 * cfg.perimeter_margin
            th = min(max(self.meas_theta, self.theta_lim[0]), self.theta_lim[1])
            a_lo, a_hi = tension.box_elongation_band(self.robot, th, th, lo_p + half, hi_p - half)
            target = min(max(self.meas_l, a_lo), a_hi) if a_lo <= a_hi else self.meas_l
            vl = cfg.elongation_rate_max * dt
            self.sp_theta = th
            self.sp_l = self.meas_l + max(-vl, min(vl, target - self.meas_l))
            self.sp_l = min(max(self.sp_l, self.l_lim[0]), self.l_lim[1])
            self._reach.push(now, self.sp_theta, self.sp_l)
            return bits0, False, 0.0

        goal, bits = self._goals(dt)
        vth = cfg.theta_rate_max * dt
        d_theta = goal - self.sp_theta
        if abs(d_theta) > vth:
            d_theta = math.copysign(vth, d_theta)
            bits |= LIMIT_THETA_RATE

        if self.mode == MODE_TENSIONED:
            l_lo, l_hi = self.l_lim

            def l_target_at(th: float, s: float) -> float:
                return min(max(tension.tensioned_elongation_scalar(self.robot, th), l_lo), l_hi)
            # Re-tensioning: l is off the curve (after a relaxed phase or a recovery).
            off = abs(l_target_at(self.sp_theta, 0.0) - self.sp_l)
            if off > cfg.sync_tolerance:
                ok, th_n, ln, b, _ = self._candidate(0.0, 0.0, l_target_at, box, dt)
                # Candidate with s = 0 fails the sync test by construction; it is admissible
                # as a box (ln is clipped into the band), which is all that matters here.
                self.sp_l = ln
                self._reach.push(now, self.sp_theta, self.sp_l)
                return bits | b, True, 0.0
        else:
            l_goal, lbits = self._elongation_goal(dt)
            bits |= lbits
            # Targets aim a quarter margin inside the band: a joint that settles a hair off its
            # set-point then does not sit beyond the edge the box check uses (no stall there).
            inset = TARGET_INSET * cfg.perimeter_margin
            lo_p, hi_p = self.perimeter_limits()
            lo_p, hi_p = lo_p + inset, hi_p - inset
            band_goal = tension.box_elongation_band(self.robot, goal, goal, lo_p, hi_p)
            l_goal_c = min(max(l_goal, band_goal[0]), band_goal[1])
            if l_goal_c > l_goal + 1e-12:
                bits |= LIMIT_TRACK_MIN
            elif l_goal_c < l_goal - 1e-12:
                bits |= LIMIT_TRACK_MAX
            d_l = l_goal_c - self.sp_l
            vl = cfg.elongation_rate_max * dt
            k = 1.0
            if abs(d_l) > vl:
                k = min(k, vl / abs(d_l))
            full_theta = goal - self.sp_theta
            if abs(full_theta) > vth:
                k = min(k, vth / abs(full_theta))
            d_theta = k * full_theta
            sp_l0 = self.sp_l

            def l_target_at(th: float, s: float) -> float:
                want = sp_l0 + s * k * d_l
                b = tension.box_elongation_band(self.robot, th, th, lo_p, hi_p)
                return min(max(want, b[0]), b[1])

        s, best, over = self._search(d_theta, l_target_at, box, dt)
        if s < 1.0 and self.mode == MODE_RELAXED:
            # The coordinated straight line is blocked (typically l at an edge of the band and
            # θ moving the band away from it): let l lead towards its goal at its full rate
            # and θ follow as far as the box allows (a staircase along the band edge).
            def l_lead_at(th: float, s_: float) -> float:
                b_ = tension.box_elongation_band(self.robot, th, th, lo_p, hi_p)
                return min(max(l_goal_c, b_[0]), b_[1])
            s2, best2, over2 = self._search(d_theta, l_lead_at, box, dt)
            if s2 >= s and best2[0]:
                s, best, over = s2, best2, over2
        ok, th_n, ln, b, _ = best
        if not ok:
            # Not even s = 0 passes (tensioned sync at the band edge): stay put.
            th_n, ln = self.sp_theta, self.sp_l
        if over is not None:
            # Which limit stopped the step: look just past the admissible fraction.
            th_lo, th_hi = min(box[0], over[1]), max(box[1], over[1])
            bits |= self._box_ok(th_lo, th_hi, min(box[2], over[2]), max(box[3], over[2]))[1]
            if self.mode == MODE_TENSIONED:
                bits |= LIMIT_ELONGATION_RATE if over[3] & LIMIT_ELONGATION_RATE else 0
        self.sp_theta, self.sp_l = th_n, ln
        self._reach.push(now, th_n, ln)
        return bits | b, False, s

    # ------------------------------------------------------------------ a tick
    def step(self, now: float) -> ServoState:
        """Compute this tick's motor commands and state; ``now`` in s (monotonic)."""
        cfg = self.config
        c = self.counters
        c["ticks"] += 1
        reasons: list[str] = []
        feedback_ok = now - self.t_feedback <= cfg.joint_timeout
        if math.isfinite(self.meas_theta):
            p_meas = tension.perimeter_scalar(self.robot, self.meas_theta, self.meas_l)
            if feedback_ok and not (self.robot.track_min_length <= p_meas <= self.robot.track_max_length):
                c["violations"] += 1
        else:
            p_meas = math.nan
        commands_ok = cfg.command_timeout <= 0.0 or now - self.t_command <= cfg.command_timeout
        twist_ok = cfg.cmd_vel_timeout <= 0.0 or now - self.t_twist <= cfg.cmd_vel_timeout
        if not math.isfinite(self.t_feedback):
            reasons.append("no joint feedback yet")
        elif not feedback_ok:
            reasons.append(f"joint feedback stale ({now - self.t_feedback:.2f} s > {cfg.joint_timeout:.2f} s)")
        if not math.isfinite(self.t_command):
            reasons.append("no front-part command yet")
        elif not commands_ok:
            reasons.append(f"front-part commands silent ({now - self.t_command:.2f} s)")
        if not math.isfinite(self.t_twist):
            reasons.append("no cmd_vel yet")
        elif not twist_ok:
            reasons.append(f"cmd_vel silent ({now - self.t_twist:.2f} s)")
        if self.estop:
            reasons.insert(0, "emergency stop")

        bits, retension, frac = 0, False, 0.0
        # The box counts from when the latest sample was taken, not from this tick: while
        # feedback is late or missing, every set-point issued since stays in it.
        self._reach.prune(self.t_feedback, cfg.feedback_latency)
        front_run = feedback_ok and commands_ok and not self.estop
        if front_run:
            if self._front_held or not math.isfinite(self.sp_theta):
                self._restart_from_measurement(now)
            self._front_held = False
            bits, retension, frac = self._move(now)
        else:
            if not self._front_held:
                c["holds"] += 1
            self._front_held = True
            self._reach.push(now, math.nan, math.nan)
            if math.isfinite(self.meas_theta):
                self.sp_theta, self.sp_l = self.meas_theta, self.meas_l  # reported only

        tracks_run = feedback_ok and twist_ok and not self.estop
        if tracks_run:
            target = twist_to_tracks(self.twist[0], self.twist[1], self.robot.track_gauge, cfg.max_track_speed)
        else:
            target = TrackSpeeds(0.0, 0.0)
        self.tracks = limit_acceleration(self.tracks, target, cfg.max_track_acceleration, cfg.period)
        if not tracks_run:
            self.tracks = TrackSpeeds(0.0, 0.0)

        r = self.robot
        if self.estop:
            motors = tuple(MotorOutput(n, MOTOR_DISABLED, 0.0) for n in
                           (r.left_track_joint, r.right_track_joint, r.front.name, r.elongation.name))
        else:
            track_mode = MOTOR_VELOCITY if tracks_run else MOTOR_HOLD
            front_mode = MOTOR_POSITION if front_run else MOTOR_HOLD
            sp_t = self.sp_theta if math.isfinite(self.sp_theta) else 0.0
            sp_l = self.sp_l if math.isfinite(self.sp_l) else 0.0
            motors = (
                MotorOutput(r.left_track_joint, track_mode, self.tracks.left if tracks_run else 0.0),
                MotorOutput(r.right_track_joint, track_mode, self.tracks.right if tracks_run else 0.0),
                MotorOutput(r.front.name, front_mode, sp_t if front_run else 0.0, cfg.theta_rate_max),
                MotorOutput(r.elongation.name, front_mode, sp_l if front_run else 0.0, cfg.elongation_rate_max),
            )

        if math.isfinite(self.meas_theta):
            band_lo, band_hi = tension.box_elongation_band(r, self.meas_theta, self.meas_theta)
        else:
            band_lo = band_hi = math.nan
        p_sp = (tension.perimeter_scalar(r, self.sp_theta, self.sp_l)
                if math.isfinite(self.sp_theta) else math.nan)
        holding = self.estop or not (front_run and tracks_run)
        state = ServoState(
            mode=self.mode,
            theta_command=self.theta_cmd,
            elongation_command=(tension.tensioned_elongation_scalar(r, self.theta_cmd)
                                if self.mode == MODE_TENSIONED and math.isfinite(self.theta_cmd) else self.l_cmd),
            theta_setpoint=self.sp_theta,
            elongation_setpoint=self.sp_l,
            theta_measured=self.meas_theta,
            elongation_measured=self.meas_l,
            perimeter=p_meas,
            perimeter_setpoint=p_sp,
            perimeter_min=r.track_min_length,
            perimeter_max=r.track_max_length,
            slack=r.track_nominal_length - p_meas if math.isfinite(p_meas) else math.nan,
            elongation_band_low=band_lo,
            elongation_band_high=band_hi,
            active_limits=bits,
            holding=holding,
            hold_reason="; ".join(reasons) if holding else "",
            violations=c["violations"],
            motors=motors,
            tracks=self.tracks,
            retensioning=retension,
            step_fraction=frac,
        )
        self._last_state = state
        return state

    @property
    def last_state(self) -> ServoState | None:
        return self._last_state
