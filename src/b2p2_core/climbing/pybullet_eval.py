"""Run the climber's runtime logic (the node's ClimberCore) in the pybullet simulator, in process.

A development harness: the figures that count come from the node graph (``evaluate_climber
--simulator graph``). It uses the simulator of :mod:`b2p2_core.sim` and feeds the node's
:class:`~b2p2_core.climbing.controller.ClimberCore` what the node gets: the sensor board's
frames (:class:`~b2p2_core.sim.sensors.SimSensors`, 100 Hz, noisy SHARP voltages and
inclinometer counts) converted exactly as the ``sensor_board_driver`` converts them
(:class:`~b2p2_core.sensors.board.SensorBoardConverter`: filtered ranges, ir/distance from
the nose, lateral ranges, chassis roll and inclination, γ), the θ and l encoders and the
track odometry (drive-pulley angle × radius, as the motor driver reports it). The core
ticks at the node's 20 Hz and its commands go to the tracks (forward speed and the heading
keeping's turn rate) and to the front part. Nothing of the ground truth reaches the
controller: the ground truth only judges (steps climbed, the top, a tip-over).

The climber's own DONE ends a run: success needs the ground truth's top (every step
climbed) *and* no DONE before it; a robot at the top whose climber has not said DONE yet
keeps driving until it does (or faults). After a disengage the robot is watched with the
tracks stopped: a failed climb must end stopped and upright.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..sensors.board import SensorBoardConverter
from ..sim.engine import Simulation
from ..sim.sensors import SensorConfig, SimSensors
from ..sim.world import stair_world_mapping, world_from_mapping
from ..stairs import Stair
from .controller import DONE, ClimberConfig, ClimberCore
from .heading import HeadingConfig
from .network import NetworkSpec

CONTROL_PERIOD = 0.05  # s, the stair_climber node's 20 Hz
FRAME_PERIOD = 0.01    # s, the sensor board's 100 Hz


@dataclass
class PybulletOutcome:
    success: bool
    tipped: bool
    steps_climbed: int
    n_steps: int
    time: float
    max_inclination: float
    reason: str
    done: bool = False  # the climber declared the top (DONE)
    max_yaw: float = 0.0  # rad, largest |yaw| to the stair's axis while engaged (ground truth)
    max_offset: float = 0.0  # m, largest |lateral drift| from the start while engaged (ground truth)


def stair_world(stair: Stair, walls: bool = True, start_y: float = 0.0, start_yaw: float = 0.0):
    """The world of one stair: in a stairwell (``walls``), the robot at (0, start_y, start_yaw)."""
    return world_from_mapping(stair_world_mapping(stair, walls, start_y, start_yaw))


def run_stair(weights: np.ndarray, spec: NetworkSpec, stair: Stair, timeout: float = 120.0,
              speed: float = 0.20, seed: int = 0, max_inclination: float = ClimberConfig.max_inclination,
              settle_time: float = 3.0, walls: bool = True, start_y: float = 0.0, start_yaw: float = 0.0,
              heading: HeadingConfig | None = None, trace: list | None = None,
              descent_posture: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None
              ) -> PybulletOutcome:
    """Climb ``stair`` with the node's logic, or go down it when it starts the robot at its top
    (``stair.start == "top"``: facing down, the climber engaged to descend; ``steps_climbed``
    then counts the steps descended); ``max_inclination`` is its tip-over margin (rad, the
    node's default). ``walls``: the stair in a stairwell (the lateral range finders see
    its walls); ``start_y`` (m) / ``start_yaw`` (rad): the robot's start off the stair's axis.
    ``trace``: a list that gets one row per control tick: (t, true yaw, true y, estimated yaw,
    estimated offset, turn rate, left range, right range, inclination) in s, rad and m.
    ``descent_posture``: the front part's policy going down (None: the hand descent posture)."""
    descend = stair.start == "top"
    world = stair_world(stair, walls, start_y, start_yaw)
    sim = Simulation(world=world)
    try:
        r = sim.robot
        sensors = SimSensors(sim, SensorConfig(seed=seed))
        conv = SensorBoardConverter.from_config({})
        geometry = {"axle_2_3_min": r.axle_2_3_min, "pulley_radius": r.pulley_radius, "axle_1_2": r.axle_1_2,
                    "support_x": float(r.sensors.get("ir_support", {}).get("xyz", [r.axle_1_2])[0])}
        hcfg = heading or HeadingConfig.for_robot(r)
        core = ClimberCore(weights, spec, ClimberConfig(forward_speed=speed, max_inclination=max_inclination,
                                                        heading=hcfg), descent_posture=descent_posture)

        def done_steps(g) -> int:
            return g.steps_descended if descend else g.steps_climbed
        rad = r.pulley_radius
        dt = sim.params.time_step
        per_frame = max(1, int(round(FRAME_PERIOD / dt)))
        nos = world.nosings()
        x_goal = float(nos[-1, 0]) + 0.4 if len(nos) else 1.0
        goal = "bottom" if descend else "top"
        n = len(stair.steps)
        engaged = top = False
        next_tick = 0.0
        max_yaw = max_off = 0.0
        g = sim.ground_truth()
        out = None
        while sim.time < timeout:
            js = sim.joint_state()
            now = sim.time
            b = conv.convert(sensors.frame(sensors.sample()), js.position[3], geometry)
            core.on_distance(b.distance_from_nose, now)
            core.on_front(b.gamma, now)
            core.on_chassis(-b.chassis_pitch, now, b.chassis_roll)
            core.on_lateral(b.lateral[0].distance, b.lateral[1].distance, now)
            core.on_front_ranges([f.distance for f in b.front], now)
            core.on_joints(js.position[2], js.position[3], now)
            core.on_tracks(js.position[0] * rad, js.position[1] * rad, now)
            if now + 1e-9 >= next_tick:
                next_tick += CONTROL_PERIOD
                if not engaged:
                    engaged, _ = core.request(True, "pybullet_eval", now, descend=descend)
                out = core.step(now)
                if trace is not None:
                    trace.append((now, g.yaw, float(g.position[1]), out.heading, out.lateral_offset, out.turn_rate,
                                  b.lateral[0].distance, b.lateral[1].distance, out.inclination_input))
                if out.state == DONE:
                    at_top = top or done_steps(g) >= n
                    verdict = f"{goal} reached, climber DONE" if at_top else \
                        f"climber DONE before the {goal} ({done_steps(g)}/{n} steps)"
                    return PybulletOutcome(at_top, False, done_steps(g), n, sim.time, g.max_inclination,
                                           f"{verdict}: height estimate {out.height:.2f} m, "
                                           f"{out.top_travel:.2f} m level at the {goal}", True, max_yaw, max_off)
                if engaged and not out.engaged:
                    return _settle(sim, js, g, top, settle_time, per_frame, out.reason, n, max_yaw, max_off,
                                   done_steps, goal)
                if out.publish_command:
                    half = 0.5 * r.track_gauge * out.turn_rate
                    sim.command_tracks(out.speed - half, out.speed + half)
                    sim.command_front(out.theta, out.elongation)
            sim.step(per_frame)
            g = sim.ground_truth()
            if engaged:
                off_axis = g.yaw - (math.pi if descend else 0.0)  # the stair's axis, up or down
                max_yaw = max(max_yaw, abs(math.atan2(math.sin(off_axis), math.cos(off_axis))))
                max_off = max(max_off, abs(float(g.position[1]) - start_y))
            if g.tipped_over:
                return PybulletOutcome(False, True, done_steps(g), n, sim.time, g.max_inclination, "tipped over",
                                       False, max_yaw, max_off)
            top = top or (done_steps(g) >= n if descend else g.position[0] > x_goal)
        return PybulletOutcome(top, False, done_steps(g), n, sim.time, g.max_inclination,
                               f"{goal} reached, timeout before the climber's DONE" if top else "timeout",
                               False, max_yaw, max_off)
    finally:
        sim.close()


def _settle(sim, js, g, top: bool, settle_time: float, per: int, reason: str, n: int, max_yaw: float,
            max_off: float, done_steps, goal: str) -> PybulletOutcome:
    """Disengaged: tracks stopped, the front part held; the physics runs on to see whether
    the robot stays up."""
    sim.command_tracks(0.0, 0.0)
    sim.command_front(js.position[2], js.position[3])
    t_end = sim.time + settle_time
    while sim.time < t_end and not g.tipped_over:
        sim.step(per)
        g = sim.ground_truth()
    return PybulletOutcome(top and not g.tipped_over, g.tipped_over, done_steps(g), n, sim.time,
                           g.max_inclination, (f"{goal} reached, then " if top else "") + reason
                           + (", then tipped over" if g.tipped_over else ""), False, max_yaw, max_off)
