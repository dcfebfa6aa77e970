"""Run the climber's runtime logic (the node's ClimberCore) in the pybullet simulator, in process.

Uses the simulator engineer's :mod:`b2p2_core.sim` (Simulation, SimSensors, worlds): the
same network and the same safety/phase logic as the ``stair_climber`` node, fed by the
simulated SHARP beams (the nearest of the four front beams, measured from the IR support:
``distance_reference = sensor``), the simulated front inclinometer γ and the θ encoder
(β = γ − θ) and the track odometry (drive-pulley angle × radius, as the motor driver
reports it), at the node's 20 Hz. Tracks: the forward speed with the heading kept by a
proportional correction on the ground-truth yaw (the thesis uses its lateral IR sensors,
§5.7). The climber's own DONE ends a run: success needs the ground truth's top (every step
climbed) *and* no DONE before it; a robot at the top whose climber has not said DONE yet
keeps driving until it does (or faults). The full ROS graph (simulator → drivers → climber →
tension servo) is the bringup's job; this entry point gives the pybullet figures next to the
quasi-static ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..stairs import Stair
from .controller import DONE, ClimberConfig, ClimberCore
from .network import NetworkSpec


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


def run_stair(weights: np.ndarray, spec: NetworkSpec, stair: Stair, timeout: float = 120.0,
              speed: float = 0.20, seed: int = 0, max_inclination: float = ClimberConfig.max_inclination,
              settle_time: float = 3.0) -> PybulletOutcome:
    """Climb ``stair`` with the node's logic; ``max_inclination`` is its tip-over margin (rad,
    the node's default). After a disengage the robot is watched for ``settle_time`` s (sim
    time) with the tracks stopped: it either stays up (not a tip-over) or falls."""
    from ..sim.engine import Simulation
    from ..sim.sensors import SensorConfig, SimSensors
    from ..sim.world import world_from_mapping

    world = world_from_mapping({"name": stair.name or "stair", "obstacles": [{"type": "stair", "stair": stair.to_mapping()}]})
    sim = Simulation(world=world)
    try:
        sensors = SimSensors(sim, SensorConfig(seed=seed))
        core = ClimberCore(weights, spec, ClimberConfig(forward_speed=speed, distance_reference="sensor",
                                                        sensor_timeout=1e9, max_inclination=max_inclination))
        rad = sim.robot.pulley_radius
        dt = sim.params.time_step
        per = max(1, int(round(0.05 / dt)))
        nos = world.nosings()
        x_goal = float(nos[-1, 0]) + 0.4 if len(nos) else 1.0
        n = len(stair.steps)
        engaged = top = False
        g = sim.ground_truth()
        while sim.time < timeout:
            snap = sensors.sample()
            fd = [d for d in snap.front_distance if math.isfinite(d)]
            js = sim.joint_state()
            now = sim.time
            core.on_distance(min(fd) if fd else math.inf, now)
            core.on_front(snap.gamma, now)
            core.on_chassis(-g.pitch, now)
            core.on_joints(js.position[2], js.position[3], now)
            core.on_tracks(js.position[0] * rad, js.position[1] * rad, now)
            if not engaged:
                ok, why = core.request(True, "pybullet_eval", now)
                engaged = ok
            out = core.step(now)
            if out.state == DONE:
                at_top = top or g.steps_climbed >= n
                verdict = "top reached, climber DONE" if at_top else \
                    f"climber DONE before the top ({g.steps_climbed}/{n} steps)"
                return PybulletOutcome(at_top, False, g.steps_climbed, n, sim.time, g.max_inclination,
                                       f"{verdict}: height estimate {out.height:.2f} m, "
                                       f"{out.top_travel:.2f} m level at the top", True)
            if not out.engaged:
                # disengaged (the tip-over margin, a fault): the tracks stop, the front part
                # holds; let the physics run on to see whether the robot stays up
                sim.command_tracks(0.0, 0.0)
                sim.command_front(js.position[2], js.position[3])
                t_end = sim.time + settle_time
                while sim.time < t_end and not g.tipped_over:
                    sim.step(per)
                    g = sim.ground_truth()
                return PybulletOutcome(top and not g.tipped_over, g.tipped_over, g.steps_climbed, n, sim.time,
                                       g.max_inclination, ("top reached, then " if top else "") + out.reason)
            err = math.atan2(math.sin(-g.yaw), math.cos(-g.yaw))
            dv = max(-0.5 * speed, min(0.5 * speed, 0.8 * err * sim.robot.track_gauge))
            sim.command_tracks(out.speed - dv, out.speed + dv)
            sim.command_front(out.theta, out.elongation)
            sim.step(per)
            g = sim.ground_truth()
            if g.tipped_over:
                return PybulletOutcome(False, True, g.steps_climbed, n, sim.time, g.max_inclination, "tipped over")
            top = top or g.position[0] > x_goal
        return PybulletOutcome(top, False, g.steps_climbed, n, sim.time, g.max_inclination,
                               "top reached, timeout before the climber's DONE" if top else "timeout")
    finally:
        sim.close()
