"""The stair climber's runtime logic, ROS-free (the node b2p2_control/stair_climber wraps it).

Inputs arrive with their receive time (s, any monotonic or ROS clock): the distance of
``ir/distance`` (m; NaN = invalid, +inf = nothing in range), the chassis and front
inclinometers (nose-up inclination, rad; the node converts REP 103 pitch: inclination =
-pitch) and the joint state (theta, l). :meth:`ClimberCore.step` runs at the node's fixed
rate and returns what to publish. Safety rules, each disengaging with a reason:
stale input (older than ``sensor_timeout``), invalid distance for longer than
``invalid_timeout``, |inclination| beyond ``max_inclination`` (the tip-over margin),
operator override (a front-part command from another source while engaged).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .model import PlanarRobot
from .network import NetworkSpec, forward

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
    done_inclination: float = math.radians(3.0)  # rad: level again at the top
    done_time: float = 1.5  # s level with nothing ahead after climbing -> DONE
    transfer_drop: float = math.radians(6.0)  # rad: pitch drop counted as one mass transfer
    #: s: pitched beyond hook_inclination with the inclination inside +-stall_band and the
    #: network's distance inside +-stall_distance the whole time: the robot is jammed on the
    #: stair with the tracks slipping -> disengage (stop the tracks before the slip turns it
    #: sideways); 0 disables. A climb moves the distance to the next riser (or the pitch, on
    #: the last step) by more than that within a step. The pitch alone is not enough: on a
    #: stair whose nosings the chassis spans, it stays at the stair angle all the way up.
    stall_time: float = 6.0
    stall_band: float = math.radians(2.0)  # rad
    stall_distance: float = 0.05  # m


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


@dataclass
class ClimberCore:
    weights: np.ndarray
    spec: NetworkSpec = field(default_factory=NetworkSpec)
    config: ClimberConfig = field(default_factory=ClimberConfig)
    model: PlanarRobot = field(default_factory=PlanarRobot.from_robot)

    def __post_init__(self) -> None:
        self.weights = np.asarray(self.weights, dtype=float).reshape(1, -1)
        self.distance = _Input()
        self.chassis = _Input()
        self.gamma = _Input()
        self.theta = _Input()
        self.elongation = _Input(value=float(self.model.relaxed_elongation(0.0)))
        self.engaged = False
        self.state = DISENGAGED
        self.reason = "not engaged yet"
        self.invalid_since: float | None = None
        self.steps = 0
        self._peak = 0.0
        self._armed = False
        self._level_since: float | None = None
        self._climbed = False
        self._stop_pending = False
        self._stall_ref = (math.nan, math.nan)
        self._stall_since: float | None = None
        self.counters = {"invalid_distance": 0, "stale_disengage": 0, "overrides": 0, "rejected_inputs": 0,
                         "stalls": 0}

    # -- inputs -----------------------------------------------------------------------
    def on_distance(self, rng: float, now: float) -> None:
        if math.isnan(rng):
            self.counters["invalid_distance"] += 1
        self.distance = _Input(float(rng), now)

    def on_chassis(self, inclination: float, now: float) -> None:
        if math.isfinite(inclination):
            self.chassis = _Input(float(inclination), now)
        else:
            self.counters["rejected_inputs"] += 1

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

    def on_foreign_command(self, source: str, now: float) -> None:
        """A front-part command from someone else: an operator override while engaged."""
        if self.engaged:
            self.counters["overrides"] += 1
            self._disengage(FAULT, f"operator override by '{source}'")

    # -- engage -----------------------------------------------------------------------
    def request(self, engage: bool, source: str, now: float) -> tuple[bool, str]:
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
        self.engaged = True
        self.state = APPROACH
        self.reason = f"engaged by {source or 'request'}"
        self.steps, self._peak, self._armed, self._climbed, self._level_since = 0, 0.0, False, False, None
        self.invalid_since = None
        self._stall_since = None
        return True, self.reason

    def _disengage(self, state: int, reason: str) -> None:
        self.engaged = False
        self.state = state
        self.reason = reason
        self._stop_pending = True

    # -- helpers ----------------------------------------------------------------------
    def _input_problem(self, now: float) -> str:
        t = self.config.sensor_timeout
        for name, inp in (("ir/distance", self.distance), ("imu/front", self.gamma), ("joint_states", self.theta)):
            if now - inp.stamp > t:
                return f"stale {name} ({'never received' if inp.stamp == -math.inf else f'{now - inp.stamp:.2f} s old'})"
        return ""

    def inclination(self) -> float:
        """beta = gamma - theta (5.5), nose-up, rad."""
        return self.gamma.value - self.theta.value

    def network_distance(self) -> float:
        """The network's input: the level range from the IR support, clipped to the sensor's range (m)."""
        d = self.distance.value
        if math.isnan(d):
            return math.nan
        if self.config.distance_reference == "nose" and math.isfinite(d):
            from ..sensors.board import nose_offset  # the drivers' definition of the nose offset

            r = self.model.robot
            mount = r.sensors.get("ir_support", {}).get("xyz", [r.axle_1_2, 0, 0.08])
            d = d + nose_offset(self.gamma.value, self.elongation.value, r.axle_2_3_min, r.pulley_radius,
                                float(mount[0]), r.axle_1_2)
        if not math.isfinite(d) or d > self.config.ir_max:
            return self.config.ir_max
        return max(d, self.config.ir_min)

    # -- the fixed-rate step ----------------------------------------------------------
    def step(self, now: float) -> Output:
        cfg = self.config
        beta = self.inclination() if math.isfinite(self.gamma.value) and math.isfinite(self.theta.value) else math.nan
        d_in = self.network_distance()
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
            if self.engaged and self._stalled(beta, d_in, now):
                self.counters["stalls"] += 1
                self._disengage(FAULT, f"stalled: inclination {math.degrees(beta):.1f} deg and distance "
                                       f"within +-{math.degrees(cfg.stall_band):.1f} deg / "
                                       f"+-{cfg.stall_distance:.2f} m for {cfg.stall_time:.1f} s "
                                       f"(jammed, tracks slipping)")
        if not self.engaged:
            stop, self._stop_pending = self._stop_pending, False
            return Output(False, math.nan, math.nan, 0.0, self.state, False, self.reason, d_in, beta, self.steps, stop)
        d_use = cfg.ir_max if math.isnan(d_in) else d_in  # short invalid spells: nothing ahead
        theta_cmd = float(forward(self.weights, np.array([d_use]), np.array([beta]), self.spec)[0])
        theta_cmd = min(max(theta_cmd, self.model.theta_min), self.model.theta_max)
        l_cmd = float(self.model.relaxed_elongation(theta_cmd))
        self._phase(beta, d_use, now)
        if self.state == DONE:
            self._disengage(DONE, f"done: {self.steps} mass transfers, level at the top")
            return Output(False, math.nan, math.nan, 0.0, DONE, False, self.reason, d_in, beta, self.steps, True)
        return Output(True, theta_cmd, l_cmd, cfg.forward_speed, self.state, True, self.reason, d_in, beta, self.steps)

    def _stalled(self, beta: float, d: float, now: float) -> bool:
        """True once the pitched robot's inclination and distance have stayed in their bands for stall_time."""
        cfg = self.config
        if cfg.stall_time <= 0 or not math.isfinite(beta) or abs(beta) <= cfg.hook_inclination:
            self._stall_since = None
            return False
        d = cfg.ir_max if math.isnan(d) else d
        b0, d0 = self._stall_ref
        if self._stall_since is None or abs(beta - b0) > cfg.stall_band or abs(d - d0) > cfg.stall_distance:
            self._stall_ref, self._stall_since = (beta, d), now
            return False
        return now - self._stall_since >= cfg.stall_time

    def _phase(self, beta: float, d: float, now: float) -> None:
        cfg = self.config
        if beta > cfg.hook_inclination:
            self._climbed = True
        # mass transfers: a nose-down drop of transfer_drop from a pitch peak
        self._peak = max(self._peak, beta)
        if beta < self._peak - cfg.transfer_drop and self._peak > cfg.hook_inclination:
            self.steps += 1
            self._peak = beta
        self._peak = max(self._peak, beta)
        nothing_ahead = d >= cfg.ir_max - 1e-9
        if not self._climbed:
            self.state = APPROACH
        elif nothing_ahead and abs(beta) < cfg.done_inclination:
            self._level_since = now if self._level_since is None else self._level_since
            self.state = DONE if now - self._level_since >= cfg.done_time else LAST_STEP
        else:
            self._level_since = None
            self.state = LAST_STEP if nothing_ahead else INTERMEDIATE
