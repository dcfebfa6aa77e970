"""The stair climber's runtime logic, ROS-free (the node b2p2_control/stair_climber wraps it).

Inputs arrive with their receive time (s, any monotonic or ROS clock): the distance of
``ir/distance`` (m, REP 117: NaN = invalid, +inf = nothing in range, -inf = too close), the
chassis and front inclinometers (nose-up inclination, rad; the node converts REP 103 pitch:
inclination = -pitch; the chassis roll too), the joint state (theta, l), the track odometry
(belt travel of the left and right tracks, m) and the two lateral ranges (m, REP 117).
:meth:`ClimberCore.step` runs at the node's fixed rate and returns what to publish: the
front part's posture from the network, the forward speed and the turn rate that keeps the
heading square to the stair (:mod:`b2p2_core.climbing.heading`, thesis §5.7). Safety
rules, each disengaging with a reason: stale input (older than ``sensor_timeout``),
invalid distance for longer than ``invalid_timeout``,
|inclination| beyond ``max_inclination`` (the tip-over margin), operator override (a
front-part command from another source while engaged), a stall, and a top that cannot be
confirmed within ``top_timeout`` of being level again after climbing.

The top (DONE) is declared only on the climber's own evidence: (a) the height estimate
since engagement (odometry times the sine of beta, summed) has reached
``min_climb_height`` and at least one mass transfer was counted; (b) the last step was
seen from the stair (nothing ahead, +inf or ``ir_max`` and beyond, while still pitched
beyond ``hook_inclination``) and no obstacle (a nearer range, or -inf: at the nose) has
been ahead since; (c) the chassis has been level (|beta| < ``done_inclination``) with
nothing ahead over ``done_distance`` of net forward odometry.

Engaged to descend (``request(..., descend=True)``, the robot on the top landing facing down
the stair), the front part is held by the descent posture (by default the hand-written one,
``network.descent_hand_policy``: 30 deg below the chassis line, leading down each riser) at
``descent_speed``; the same input, margin (nose-down as nose-up), override and stall rules
apply. The lowered front part props the chassis up on flat ground
(``model.flat_inclination``, 15 deg at -30 deg): the descent's phases, height estimate and
mass transfers read the path's slope, the inclination less that one. The bottom (DONE)
needs: nose-down beyond ``hook_inclination`` since engagement, the height estimate at or
below ``-min_climb_height``, one mass transfer (a nose-up recovery by ``transfer_drop`` from a
nose-down trough), then level over ``descent_done_distance`` of net forward odometry (longer
than an intermediate landing's level stretch under the robot). Level for ``top_timeout``
after going down without that: FAULT; ``descent_edge_distance`` of odometry without ever going
nose-down (no top edge): FAULT. The stall detector watches the slope: a robot jammed
nose-down, or pushing level against an obstacle, is stopped after ``stall_time``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..sensors.board import nose_offset
from .heading import HeadingConfig, HeadingKeeper
from .model import PlanarRobot, flat_inclination
from .network import NetworkSpec, descent_hand_policy, forward

# ClimberState.STATE_* (kept numeric here: no ROS import in the core)
DISENGAGED, APPROACH, INTERMEDIATE, LAST_STEP, DONE, FAULT = 0, 1, 2, 3, 4, 5


@dataclass
class ClimberConfig:
    forward_speed: float = 0.20  # m/s while engaged (the speed used in training)
    sensor_timeout: float = 0.5  # s
    invalid_timeout: float = 1.0  # s of continuously invalid distance
    max_inclination: float = math.radians(65.0)  # rad: tip-over margin
    ir_min: float = 0.03
    ir_max: float = 0.80
    distance_reference: str = "nose"  # what ir/distance measures: "nose" (driver default) or "sensor"
    hook_inclination: float = math.radians(5.0)  # rad: climbing has started
    done_inclination: float = math.radians(3.0)  # rad: |beta| below it is level (at the top: rule c)
    #: m of net forward odometry level with nothing ahead, after the last step was seen from
    #: the stair, before DONE (rule c): the whole track gets onto the landing (chassis 0.32 m)
    done_distance: float = 0.50
    #: m: the height estimate (sum of odometry x sin beta since engagement) needed for DONE
    #: (rule a). Half the thesis's smallest step (0.10 m): the estimate counts travel along the
    #: chassis, not the rise the last mass transfer gives by rotation (a single 0.10 m step
    #: reads 0.064 m in pybullet).
    min_climb_height: float = 0.05
    #: s: level again after climbing (|beta| < done_inclination since the last pitch beyond
    #: hook_inclination) without the top confirmed: the climber fails safe (FAULT, tracks stop)
    top_timeout: float = 10.0
    transfer_drop: float = math.radians(6.0)  # rad: pitch drop counted as one mass transfer
    #: m: an odometry change larger than this between two steps is a jump (driver restart,
    #: encoder reset), not travel: ignored and counted in counters["odometry_jumps"]
    odometry_jump: float = 0.25
    #: s: pitched beyond hook_inclination with the inclination inside +-stall_band and the
    #: range ahead inside +-stall_distance the whole time: the robot is jammed on the
    #: stair with the tracks slipping -> disengage (stop the tracks before the slip turns it
    #: sideways); 0 disables. A climb moves the distance to the next riser (or the pitch, on
    #: the last step) by more than that within a step. The pitch alone is not enough: on a
    #: stair whose nosings the chassis spans, it stays at the stair angle all the way up.
    #: Level, the detector runs only against a riser (the nose within stall_distance of it):
    #: a robot that cannot hook the nosing stops instead of pushing the riser for ever.
    stall_time: float = 6.0
    stall_band: float = math.radians(2.0)  # rad
    stall_distance: float = 0.05  # m
    #: heading keeping from the lateral range finders and the track odometry
    heading: HeadingConfig = field(default_factory=HeadingConfig)
    #: m/s while engaged to descend
    descent_speed: float = 0.15
    #: m of odometry engaged to descend without going nose-down (no top edge found): FAULT
    descent_edge_distance: float = 3.0
    #: m of net forward odometry level after going down before DONE at the bottom: the robot
    #: (0.8 m) is level on a landing only over its length less the robot's
    descent_done_distance: float = 1.0


@dataclass
class _Input:
    value: float = math.nan
    stamp: float = -math.inf


@dataclass
class Output:
    publish_command: bool
    theta: float
    elongation: float
    speed: float
    state: int
    engaged: bool
    reason: str
    distance_input: float
    inclination_input: float
    steps_climbed: int
    stop: bool = False  # publish one zero cmd_vel (on disengage)
    height: float = math.nan  # m, height estimate since engagement (sum of odometry x sin beta)
    odometry: float = math.nan  # m, net belt travel since engagement (mean of the two tracks)
    top_travel: float = 0.0  # m, net forward odometry level with nothing ahead after the last step
    turn_rate: float = 0.0  # rad/s, cmd_vel angular.z (heading keeping; 0 when not driving)
    heading: float = math.nan  # rad, estimated yaw relative to the stairwell's walls (CCW > 0)
    lateral_offset: float = math.nan  # m, estimated lateral position relative to the reference (left > 0)


@dataclass
class ClimberCore:
    weights: np.ndarray
    spec: NetworkSpec = field(default_factory=NetworkSpec)
    config: ClimberConfig = field(default_factory=ClimberConfig)
    model: PlanarRobot = field(default_factory=PlanarRobot.from_robot)
    #: The front part's posture policy, (distance m, beta rad, theta rad) arrays -> theta command
    #: (rad), as the simulators call it; None: the network of ``weights`` (the node's ``policy``
    #: parameter picks it or ``network.hand_policy``).
    posture: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None
    #: The descent's posture policy, same signature; None: ``network.descent_hand_policy``
    descent_posture: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None

    def __post_init__(self) -> None:
        self.weights = np.asarray(self.weights, dtype=float).reshape(1, -1)
        self.distance = _Input()
        self.chassis = _Input()
        self.gamma = _Input()
        self.theta = _Input()
        self.elongation = _Input(value=float(self.model.relaxed_elongation(0.0)))
        self.tracks = _Input()  # m, mean belt travel of the left and right tracks
        self.track_pair = (math.nan, math.nan)  # m, belt travel of the left and right tracks
        self.lateral = (_Input(), _Input())  # m, ranges of the left and right lateral sensors
        self.ahead = _Input()  # m, nearest range of the four front sensors, from the IR support
        self.roll = _Input(value=0.0)  # rad, REP 103 chassis roll
        self.heading = HeadingKeeper(self.config.heading)
        self.engaged = False
        self.state = DISENGAGED
        self.reason = "not engaged yet"
        self.invalid_since: float | None = None
        self.counters = {"invalid_distance": 0, "stale_disengage": 0, "overrides": 0, "rejected_inputs": 0,
                         "stalls": 0, "odometry_jumps": 0, "top_unconfirmed": 0}
        self._stop_pending = False
        self.descending = False  # engaged (or last engaged) to go down
        self._reset_climb()

    def _reset_climb(self) -> None:
        """Forget the climb's evidence (at engagement)."""
        self.steps = 0
        self.height = 0.0  # m, sum of odometry x sin(beta) since engagement
        self.odometry = 0.0  # m, net belt travel since engagement
        self.top_travel = 0.0  # m, net forward odometry level with nothing ahead after the top was seen
        self._odo_last = self.tracks.value  # m, the odometry reading of the previous step
        self._pair_last = self.track_pair  # m, left and right belt travel at the previous step
        self.heading.reset()
        self._peak = 0.0
        self._trough = 0.0
        self._armed = True  # the mass-transfer counter waits for a drop (False: for the next rise)
        self._climbed = False
        self._top_seen = False  # nothing ahead while pitched, and no obstacle since
        self._level_since: float | None = None
        self._stall_ref = (math.nan, math.nan)
        self._stall_since: float | None = None
        self._no_edge = False  # going down: driven descent_edge_distance without finding the top edge

    # -- inputs -----------------------------------------------------------------------
    def on_distance(self, rng: float, now: float) -> None:
        if math.isnan(rng):
            self.counters["invalid_distance"] += 1
        self.distance = _Input(float(rng), now)

    def on_chassis(self, inclination: float, now: float, roll: float = math.nan) -> None:
        """Chassis inclination (nose-up, rad) and, when known, its REP 103 roll (rad)."""
        if math.isfinite(inclination):
            self.chassis = _Input(float(inclination), now)
        else:
            self.counters["rejected_inputs"] += 1
        if math.isfinite(roll):
            self.roll = _Input(float(roll), now)

    def on_front_ranges(self, ranges: list[float], now: float) -> None:
        """The four front range finders (m from the IR support, REP 117): the nearest finite one
        (+inf if none) is what the stall detector watches. ``ir/distance`` is referenced to the
        nose, which on a steep stair is past the riser the level beams see (-inf for most of
        the climb): the support's own range still changes as the robot moves."""
        finite = [float(r) for r in ranges if math.isfinite(r)]
        self.ahead = _Input(min(finite) if finite else math.inf, now)

    def on_lateral(self, left: float, right: float, now: float) -> None:
        """Ranges of the left and right lateral sensors (m, REP 117; NaN / +-inf: no wall)."""
        self.lateral = (_Input(float(left), now), _Input(float(right), now))

    def on_front(self, gamma: float, now: float) -> None:
        if math.isfinite(gamma):
            self.gamma = _Input(float(gamma), now)
        else:
            self.counters["rejected_inputs"] += 1

    def on_joints(self, theta: float | None, elongation: float | None, now: float) -> None:
        if theta is not None and math.isfinite(theta):
            self.theta = _Input(float(theta), now)
        if elongation is not None and math.isfinite(elongation):
            self.elongation = _Input(float(elongation), now)

    def on_tracks(self, left: float | None, right: float | None, now: float) -> None:
        """Belt travel of the left and right tracks (m, forward > 0; the node gives the drive
        pulley angle times its radius). Both are needed: the odometry is their mean."""
        if left is None or right is None:
            return
        if math.isfinite(left) and math.isfinite(right):
            self.tracks = _Input(0.5 * (float(left) + float(right)), now)
            self.track_pair = (float(left), float(right))
        else:
            self.counters["rejected_inputs"] += 1

    def on_foreign_command(self, source: str, now: float) -> None:
        """A front-part command from someone else: an operator override while engaged."""
        if self.engaged:
            self.counters["overrides"] += 1
            self._disengage(FAULT, f"operator override by '{source}'")

    # -- engage -----------------------------------------------------------------------
    def request(self, engage: bool, source: str, now: float, descend: bool = False) -> tuple[bool, str]:
        """Engage (to climb, or with ``descend`` to go down, facing down the stair) or disengage."""
        if not engage:
            if self.engaged:
                self._disengage(DISENGAGED, f"disengaged by {source or 'request'}")
                return True, self.reason
            return True, "already disengaged"
        problem = self._input_problem(now)
        if problem:
            return False, f"refused: {problem}"
        incl = self.inclination()
        if abs(incl) > self.config.max_inclination:
            return False, f"refused: inclination {math.degrees(incl):.1f} deg beyond the margin"
        cfg = self.config
        if descend and cfg.descent_speed > 0 and cfg.top_timeout <= cfg.descent_done_distance / cfg.descent_speed:
            return False, (f"refused to descend: top_timeout {cfg.top_timeout:.1f} s does not exceed "
                           f"descent_done_distance / descent_speed = {cfg.descent_done_distance / cfg.descent_speed:.1f} s "
                           "(the bottom's confirmation would always fault)")
        self.engaged = True
        self.descending = bool(descend)
        self.state = APPROACH
        self.reason = f"engaged by {source or 'request'}" + (" to descend" if descend else "")
        self._reset_climb()
        self.invalid_since = None
        return True, self.reason

    def _disengage(self, state: int, reason: str) -> None:
        self.engaged = False
        self.state = state
        self.reason = reason
        self._stop_pending = True

    # -- helpers ----------------------------------------------------------------------
    def _input_problem(self, now: float) -> str:
        t = self.config.sensor_timeout
        for name, inp in (("ir/distance", self.distance), ("imu/front", self.gamma), ("joint_states", self.theta),
                          ("joint_states track odometry", self.tracks)):
            if now - inp.stamp > t:
                return f"stale {name} ({'never received' if inp.stamp == -math.inf else f'{now - inp.stamp:.2f} s old'})"
        return ""

    def inclination(self) -> float:
        """beta = gamma - theta (5.5), nose-up, rad."""
        return self.gamma.value - self.theta.value

    def network_distance(self) -> float:
        """The network's input: the level range from the IR support, clipped to the sensor's range (m).

        -inf (too close) is an obstacle at the nose (nose reference: 0 m from the nose) or at
        the sensor's minimum (sensor reference): ``ir_min`` or the nose offset, never "nothing
        ahead". +inf and ranges beyond ``ir_max`` give ``ir_max``; NaN stays NaN."""
        d = self.distance.value
        if math.isnan(d):
            return math.nan
        if d == -math.inf:
            d = 0.0
        if self.config.distance_reference == "nose" and math.isfinite(d):
            d = d + self._nose_offset()
        if not math.isfinite(d) or d > self.config.ir_max:
            return self.config.ir_max
        return max(d, self.config.ir_min)

    def _nose_offset(self) -> float:
        """m from the level IR support to the nose (the drivers' definition, b2p2_core.sensors.board)."""
        r = self.model.robot
        mount = r.sensors.get("ir_support", {}).get("xyz", [r.axle_1_2, 0, 0.08])
        return nose_offset(self.gamma.value, self.elongation.value, r.axle_2_3_min, r.pulley_radius,
                           float(mount[0]), r.axle_1_2)

    def _nose_distance(self) -> float:
        """m from the nose to what the IR support sees ahead: -inf when too close, NaN unknown."""
        d = self.distance.value
        if self.config.distance_reference == "nose" or not math.isfinite(d):
            return d
        return d - self._nose_offset()

    def nothing_ahead(self) -> bool:
        """True for +inf or a range at ``ir_max`` and beyond; False for -inf, NaN and nearer ranges."""
        d = self.distance.value
        if d == math.inf:
            return True
        return math.isfinite(d) and self.network_distance() >= self.config.ir_max - 1e-9

    def obstacle_ahead(self) -> bool:
        """True for -inf (too close) or a finite range nearer than ``ir_max``; NaN is neither."""
        d = self.distance.value
        return not math.isnan(d) and not self.nothing_ahead()

    def _odometry_step(self) -> float:
        """Net belt travel (m) since the previous call; 0 until known, and over a jump."""
        s = self.tracks.value
        last, self._odo_last = self._odo_last, s
        if not (math.isfinite(s) and math.isfinite(last)):
            return 0.0
        ds = s - last
        if abs(ds) > self.config.odometry_jump:
            self.counters["odometry_jumps"] += 1
            return 0.0
        return ds

    def _track_steps(self) -> tuple[float, float]:
        """Belt travel of the left and right tracks (m) since the previous call; 0 over a jump."""
        (l0, r0), (l1, r1) = self._pair_last, self.track_pair
        self._pair_last = self.track_pair
        if not all(math.isfinite(v) for v in (l0, r0, l1, r1)):
            return 0.0, 0.0
        dl, dr = l1 - l0, r1 - r0
        if max(abs(dl), abs(dr)) > self.config.odometry_jump:
            return 0.0, 0.0
        return dl, dr

    def _lateral_ranges(self, now: float) -> tuple[float, float]:
        """The lateral ranges (m), NaN where stale."""
        t = self.config.sensor_timeout
        return tuple(i.value if now - i.stamp <= t else math.nan for i in self.lateral)  # type: ignore[return-value]

    def _turn_rate(self, ds: float, now: float) -> float:
        """Heading keeping: the estimator fed with this step's odometry and lateral ranges."""
        dl, dr = self._track_steps()
        left, right = self._lateral_ranges(now)
        roll = self.roll.value if now - self.roll.stamp <= self.config.sensor_timeout else math.nan
        if self.descending:
            roll = -roll  # facing down the stair, a yaw error rolls the chassis the other way
        return self.heading.step(ds, dl, dr, left, right, roll)

    def _output(self, publish: bool, theta: float, l_cmd: float, speed: float, d_in: float, beta: float,
                stop: bool = False, turn: float = 0.0) -> Output:
        est = self.heading.estimator
        return Output(publish, theta, l_cmd, speed, self.state, self.engaged, self.reason, d_in, beta, self.steps,
                      stop, self.height, self.odometry, self.top_travel, turn, est.psi,
                      est.offset())

    # -- the fixed-rate step ----------------------------------------------------------
    def step(self, now: float) -> Output:
        cfg = self.config
        beta = self.inclination() if math.isfinite(self.gamma.value) and math.isfinite(self.theta.value) else math.nan
        d_in = self.network_distance()
        ds = self._odometry_step()
        down = self.descending
        # going down, the lowered front part props the chassis up on flat ground: the path's
        # slope is the inclination less that of the posture at rest on flat ground
        slope = beta - float(flat_inclination(self.model, self.theta.value, self.elongation.value)) if down else beta
        if self.engaged:
            problem = self._input_problem(now)
            if problem:
                self.counters["stale_disengage"] += 1
                self._disengage(FAULT, problem)
            elif math.isnan(d_in):
                self.invalid_since = now if self.invalid_since is None else self.invalid_since
                if now - self.invalid_since > cfg.invalid_timeout:
                    self._disengage(FAULT, f"invalid ir/distance for {now - self.invalid_since:.2f} s")
            else:
                self.invalid_since = None
            chassis_ok = now - self.chassis.stamp <= cfg.sensor_timeout
            worst = max(abs(beta), abs(self.chassis.value) if chassis_ok else 0.0)
            if self.engaged and worst > cfg.max_inclination:
                self._disengage(FAULT, f"inclination {math.degrees(worst):.1f} deg beyond the tip-over margin "
                                       f"{math.degrees(cfg.max_inclination):.1f} deg")
            if self.engaged and self._stalled(slope, self._stall_distance(d_in, now), now):
                self.counters["stalls"] += 1
                what = "slope" if down else "inclination"
                self._disengage(FAULT, f"stalled: {what} {math.degrees(slope):.1f} deg and distance "
                                       f"within +-{math.degrees(cfg.stall_band):.1f} deg / "
                                       f"+-{cfg.stall_distance:.2f} m for {cfg.stall_time:.1f} s "
                                       f"(jammed, tracks slipping)")
        if not self.engaged:
            self._track_steps()
            stop, self._stop_pending = self._stop_pending, False
            return self._output(False, math.nan, math.nan, 0.0, d_in, beta, stop)
        turn = self._turn_rate(ds, now)
        d_use = cfg.ir_max if math.isnan(d_in) else d_in  # short invalid spells: nothing ahead
        posture = self.descent_posture if down else self.posture
        if down and posture is None:
            posture = descent_hand_policy
        if posture is None:
            theta_cmd = float(forward(self.weights, np.array([d_use]), np.array([beta]), self.spec)[0])
        else:
            theta_cmd = float(posture(np.array([d_use]), np.array([beta]), np.array([self.theta.value]))[0])
        theta_cmd = min(max(theta_cmd, self.model.theta_min), self.model.theta_max)
        l_cmd = float(self.model.relaxed_elongation(theta_cmd))
        self.odometry += ds
        if math.isfinite(slope):
            self.height += ds * math.sin(slope)
        self._count_transfers(-slope if down else slope)
        if down:
            self._phase_down(slope, ds, now)
        else:
            self._phase(slope, ds, now)
        where, what = ("bottom", "descending") if down else ("top", "climbing")
        if self.state == DONE:
            evidence = (f"level over {self.top_travel:.2f} m after going down" if down else
                        f"level with nothing ahead over {self.top_travel:.2f} m after the last step was seen")
            self._disengage(DONE, f"done: at the {where}: {evidence}, height estimate {self.height:.2f} m over "
                                  f"{self.odometry:.2f} m of odometry, {self.steps} mass transfers")
            self._stop_pending = False
            return self._output(False, math.nan, math.nan, 0.0, d_in, beta, True)
        if self.state == FAULT and self._no_edge:
            self._disengage(FAULT, f"no top edge: {self.odometry:.2f} m of odometry without going nose-down "
                                   f"(descent_edge_distance {cfg.descent_edge_distance:.2f} m)")
            self._stop_pending = False
            return self._output(False, math.nan, math.nan, 0.0, d_in, beta, True)
        if self.state == FAULT:
            self.counters["top_unconfirmed"] += 1
            self._disengage(FAULT, f"{where} not confirmed: level for {cfg.top_timeout:.1f} s after {what}, "
                                   f"{self._missing_evidence()}; height estimate {self.height:.2f} m over "
                                   f"{self.odometry:.2f} m of odometry, {self.steps} mass transfers")
            self._stop_pending = False
            return self._output(False, math.nan, math.nan, 0.0, d_in, beta, True)
        speed = cfg.descent_speed if down else cfg.forward_speed
        return self._output(True, theta_cmd, l_cmd, speed, d_in, beta, turn=turn if speed != 0.0 else 0.0)

    def _stall_distance(self, d_in: float, now: float) -> float:
        """The range the stall detector watches: the front sensors' nearest one while fresh,
        else the network's distance."""
        a = self.ahead
        if now - a.stamp <= self.config.sensor_timeout:
            return min(a.value, self.config.ir_max)
        return d_in

    def _stalled(self, beta: float, d: float, now: float) -> bool:
        """True once the robot, pitched or level against a riser, has kept its inclination and the
        range ahead in their bands for stall_time."""
        cfg = self.config
        pitched = math.isfinite(beta) and abs(beta) > cfg.hook_inclination
        # level against a riser (the nose within stall_distance of it, or too close: -inf)
        at_riser = math.isfinite(beta) and self._nose_distance() <= cfg.stall_distance
        if cfg.stall_time <= 0 or not (pitched or at_riser):
            self._stall_since = None
            return False
        d = cfg.ir_max if math.isnan(d) else d
        b0, d0 = self._stall_ref
        if self._stall_since is None or abs(beta - b0) > cfg.stall_band or abs(d - d0) > cfg.stall_distance:
            self._stall_ref, self._stall_since = (beta, d), now
            return False
        return now - self._stall_since >= cfg.stall_time

    def _count_transfers(self, beta: float) -> None:
        """Mass transfers: one per nose-down drop of ``transfer_drop`` from a pitch peak above
        ``hook_inclination``; the counter re-arms once the pitch rises again by half that."""
        cfg = self.config
        if not math.isfinite(beta):
            return
        if self._armed:
            self._peak = max(self._peak, beta)
            if self._peak > cfg.hook_inclination and beta < self._peak - cfg.transfer_drop:
                self.steps += 1
                self._armed, self._trough = False, beta
        else:
            self._trough = min(self._trough, beta)
            if beta > self._trough + 0.5 * cfg.transfer_drop:
                self._armed, self._peak = True, beta

    def _climb_evidence(self) -> bool:
        """Rule (a): the height estimate reached min_climb_height and a mass transfer was counted."""
        return self.height >= self.config.min_climb_height and self.steps >= 1

    def _missing_evidence(self) -> str:
        """What is missing for DONE, in words (the reason of a top that is not confirmed)."""
        cfg, why = self.config, []
        if self.descending:
            if self.height > -cfg.min_climb_height:
                why.append(f"height estimate {self.height:.2f} m > -min_climb_height {-cfg.min_climb_height:.2f} m")
            if self.steps < 1:
                why.append("no mass transfer counted")
            if self.top_travel < cfg.descent_done_distance:
                why.append(f"level over {self.top_travel:.2f} m < descent_done_distance {cfg.descent_done_distance:.2f} m")
            return ", ".join(why) or "no evidence missing"
        if self.height < cfg.min_climb_height:
            why.append(f"height estimate {self.height:.2f} m < min_climb_height {cfg.min_climb_height:.2f} m")
        if self.steps < 1:
            why.append("no mass transfer counted")
        if self.obstacle_ahead():
            why.append("an obstacle ahead" + (" (too close: -inf)" if self.distance.value == -math.inf else
                                              f" at {self.distance.value:.2f} m"))
        elif not self._top_seen:
            why.append("the last step was not seen from the stair (nothing ahead while pitched)")
        if self.top_travel < cfg.done_distance:
            why.append(f"level with nothing ahead over {self.top_travel:.2f} m < done_distance "
                       f"{cfg.done_distance:.2f} m")
        return ", ".join(why) or "no evidence missing"

    def _phase_down(self, beta: float, ds: float, now: float) -> None:
        """The descent's phases: APPROACH to the top edge, INTERMEDIATE going down, DONE at the
        bottom (see the module docstring), FAULT when level too long without that evidence."""
        cfg = self.config
        nose_down = math.isfinite(beta) and beta < -cfg.hook_inclination
        level = math.isfinite(beta) and abs(beta) < cfg.done_inclination
        if nose_down:
            self._climbed = True
            self._level_since = None
        self.top_travel = self.top_travel + ds if level and self._climbed else 0.0
        if not self._climbed:
            self.state = APPROACH
            if self.odometry > cfg.descent_edge_distance:
                self.state = FAULT
                self._no_edge = True
            return
        if level and self._level_since is None:
            self._level_since = now
        evidence = self.height <= -cfg.min_climb_height and self.steps >= 1
        if evidence and self.top_travel >= cfg.descent_done_distance:
            self.state = DONE
        elif self._level_since is not None and now - self._level_since > cfg.top_timeout:
            self.state = FAULT
        else:
            self.state = INTERMEDIATE

    def _phase(self, beta: float, ds: float, now: float) -> None:
        cfg = self.config
        pitched = math.isfinite(beta) and beta > cfg.hook_inclination
        level = math.isfinite(beta) and abs(beta) < cfg.done_inclination
        clear, obstacle = self.nothing_ahead(), self.obstacle_ahead()
        if pitched:
            self._climbed = True
            self._level_since = None
            if clear:
                self._top_seen = True  # the front is over the top landing: the last step
        if obstacle:
            self._top_seen = False  # a riser ahead (or at the nose): not the top
        if level and clear and self._top_seen:
            self.top_travel += ds  # net: travel backwards counts against it
        else:
            self.top_travel = 0.0
        if not self._climbed:
            self.state = APPROACH
            return
        if level and self._level_since is None:
            self._level_since = now
        if self._climb_evidence() and self.top_travel >= cfg.done_distance:
            self.state = DONE
        elif self._level_since is not None and now - self._level_since > cfg.top_timeout:
            self.state = FAULT
        else:
            self.state = LAST_STEP if clear and (pitched or self._top_seen) else INTERMEDIATE
