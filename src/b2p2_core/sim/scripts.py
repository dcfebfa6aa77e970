"""Scripted command sequences for the simulator's sanity gates (no ROS, no learning).

:class:`ScriptedClimber` is a hand-written stair/curb policy adapted
to the track-tension constraint (by default l follows the tensioned law f(θ) of 3.2, so at
θ = 0 l = 0.10 m, not 0.20 m):

- approach with the front part up (θ = 50°) at a constant belt speed;
- when the chassis inclination β (nose up > 0) exceeds ``switch_inclination`` the front
  track has hooked the nosing: lower the front part to θ = 0 (never below, which lifts
  the chassis and moves the CoG back);
- climb with θ = 0, the mass transfer happening by itself on each nosing;
- l on the tensioned law, or (``slack`` > 0, relaxed mode) ``slack`` m of belt short of it,
  which lets the belly hug the nosings (thesis §3.1.2.1);
- no progress for 3 s: toggle the phase (a higher riser after low ones needs the front up
  again; a stall with the front up on a low slope needs it down);
- keep the heading with a proportional correction of the belt speeds (the thesis uses its
  lateral IR sensors for this, §5.7; here the heading comes from the caller).

It works on measured quantities only (β, yaw, lateral offset), so it can run on ground
truth in a physics test or on sensor data.

:class:`ScriptedDescender` is the descent's hand-written sanity policy: from the top landing,
facing down, drive at a constant belt speed with the front part held ``descent_theta`` below
the chassis line (−30° by default), so that it leads down each riser and meets the tread
below before the chassis tips over the nosing; the same heading keeping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..robot import Robot
from ..tension import elongation_band, relaxed_elongation, tensioned_elongation
from .engine import Simulation


@dataclass
class ClimbCommand:
    left: float        # m/s belt speed
    right: float       # m/s
    theta: float       # rad
    elongation: float  # m
    phase: str


class _ScriptedPolicy:
    """What the scripted policies share: the lead screw's law, the θ ramp, the steering."""

    robot: Robot
    speed: float
    slack: float
    heading: float
    lateral: float
    heading_gain: float
    lateral_gain: float
    theta_rate: float
    _theta_cmd: float | None
    _last_time: float | None

    def _l(self, theta: float) -> float:
        """l (m) of the tensioned law f(θ) clipped to the lead screw, or ``slack`` m short of it."""
        r, lim = self.robot, self.robot.elongation
        if self.slack > 0.0:
            return float(relaxed_elongation(r, theta, self.slack))
        return min(max(float(tensioned_elongation(r, theta)), lim.lower), lim.upper)

    def _ramp(self, theta: float, time: float | None, theta_measured: float | None) -> float:
        """The θ command (rad) on its way to ``theta`` at ``theta_rate`` (from the measured θ at first)."""
        if time is None:
            return theta
        if self._theta_cmd is None:
            self._theta_cmd = theta_measured if theta_measured is not None else theta
        dt = 0.0 if self._last_time is None else max(0.0, time - self._last_time)
        self._last_time = time
        step = self.theta_rate * dt
        self._theta_cmd += max(-step, min(step, theta - self._theta_cmd))
        return self._theta_cmd

    def _command(self, theta: float, theta_measured: float | None, yaw: float, y: float, phase: str) -> ClimbCommand:
        """Belt speeds steering back to ``heading`` and the ``lateral`` line, and the lead screw.

        The heading reference leans toward the line by the lateral offset (facing -x, a positive
        y error is on the robot's right). l follows the law of the *measured* θ (perimeter K while
        the hull grows); toward a shorter hull it is first shortened to the target's, inside the
        relaxed band of the measured θ (slack but on the pulleys), so a lagging lead screw never
        over-stretches the belt.
        """
        ref = self.heading - math.cos(self.heading) * max(-0.3, min(0.3, self.lateral_gain * (y - self.lateral)))
        err = math.atan2(math.sin(ref - yaw), math.cos(ref - yaw))
        dv = max(-0.5 * self.speed, min(0.5 * self.speed, self.heading_gain * err * self.robot.track_gauge))
        th_m = theta if theta_measured is None else theta_measured
        l_cmd = min(self._l(th_m), self._l(theta))
        lo, _ = elongation_band(self.robot, th_m)
        l_cmd = max(l_cmd, float(lo) + 0.005)
        return ClimbCommand(self.speed - dv, self.speed + dv, theta, l_cmd, phase)


class ScriptedClimber(_ScriptedPolicy):
    """A state machine: approach -> climb (see the module docstring)."""

    def __init__(self, robot: Robot, speed: float = 0.2, approach_theta: float = math.radians(50.0),
                 climb_theta: float = 0.0, switch_inclination: float = math.radians(30.0),
                 heading_gain: float = 0.8, lateral_gain: float = 0.6, heading: float = 0.0, lateral: float = 0.0,
                 slack: float = 0.0) -> None:
        self.robot = robot
        self.speed = speed
        self.approach_theta = approach_theta
        self.climb_theta = climb_theta
        self.switch_inclination = switch_inclination
        self.heading_gain = heading_gain    # (m/s) per rad of heading error
        self.lateral_gain = lateral_gain    # rad of heading correction per m of lateral offset
        self.heading = heading
        self.lateral = lateral
        self.slack = slack  # m of belt slack kept (relaxed mode, the belly hugs nosings); 0: tensioned
        self.phase = "approach"
        self.stall_time = 3.0      # s without progress before raising the front again
        self.theta_rate = 1.0      # rad/s of the θ ramp (the motor's own limit)
        self._theta_cmd: float | None = None
        self._last_time: float | None = None
        self._best = (-math.inf, 0.0)  # (best progress m, time it was reached s)

    def update(self, inclination: float, yaw: float = 0.0, y: float = 0.0, progress: float | None = None,
               time: float | None = None, theta_measured: float | None = None) -> ClimbCommand:
        """One decision from β (rad, nose up > 0), yaw (rad), lateral offset y (m) and, optionally,
        the distance travelled (m, e.g. odometry) at ``time`` (s): no progress for ``stall_time``
        while climbing (a higher riser after low ones) raises the front part again."""
        if self.phase == "approach" and inclination > self.switch_inclination:
            self.phase = "climb"
        if progress is not None and time is not None:
            if progress > self._best[0] + 0.02:
                self._best = (progress, time)
            elif time - self._best[1] > self.stall_time:
                # Stalled: toggle (front up to hook a higher riser / front down to transfer the mass).
                self.phase = "approach" if self.phase == "climb" else "climb"
                self._best = (progress, time)
        # ramp θ so that the lead screw keeps the perimeter at K
        theta = self._ramp(self.approach_theta if self.phase == "approach" else self.climb_theta, time,
                           theta_measured)
        return self._command(theta, theta_measured, yaw, y, self.phase)


class ScriptedDescender(_ScriptedPolicy):
    """Front part lowered ``descent_theta`` below the chassis line, constant speed, heading kept
    (see the module docstring). ``heading``: the stair's downward direction (rad, π for a stair
    built along +x)."""

    def __init__(self, robot: Robot, speed: float = 0.15, descent_theta: float = math.radians(-30.0),
                 heading_gain: float = 0.8, lateral_gain: float = 0.6, heading: float = math.pi,
                 lateral: float = 0.0, slack: float = 0.0) -> None:
        self.robot = robot
        self.speed = speed
        self.descent_theta = min(max(descent_theta, robot.front.lower), robot.front.upper)
        self.heading_gain = heading_gain
        self.lateral_gain = lateral_gain
        self.heading = heading
        self.lateral = lateral
        self.slack = slack
        self.phase = "descend"
        self.theta_rate = 1.0  # rad/s of the θ ramp (the motor's own limit)
        self._theta_cmd: float | None = None
        self._last_time: float | None = None

    def update(self, yaw: float = math.pi, y: float = 0.0, time: float | None = None,
               theta_measured: float | None = None) -> ClimbCommand:
        """One decision from yaw (rad), lateral position y (m) and the time (s)."""
        return self._command(self._ramp(self.descent_theta, time, theta_measured), theta_measured, yaw, y, self.phase)


def run_climb(sim: object, speed: float = 0.2, timeout: float = 200.0, control_period: float = 0.05,
              beyond_last_nosing: float = 0.5, **kw: float) -> dict[str, float]:
    """Drive a :class:`~b2p2_core.sim.engine.Simulation` over its world with the script.

    Stops when base_link is ``beyond_last_nosing`` m past the last nosing, on tipping over
    or at ``timeout`` s of simulated time. Returns figures of the run.
    """
    assert isinstance(sim, Simulation)
    events0 = len(sim.tension.events)
    nos = sim.world.nosings()
    x_end = (nos[-1, 0] if len(nos) else 0.0) + beyond_last_nosing
    for cyl in sim.world.cylinders:  # a bumper: past its far side
        x_end = max(x_end, cyl.x + cyl.radius + beyond_last_nosing)
    pol = ScriptedClimber(sim.robot, speed=speed, lateral=sim.world.robot_start[1], **kw)
    n = max(1, int(round(control_period / sim.params.time_step)))
    for _ in range(int(round(2.5 / control_period))):  # raise the front part first
        c0 = pol.update(0.0, time=sim.time, theta_measured=sim.joint_state().position[2])
        sim.command_front(c0.theta, c0.elongation)
        sim.step(n)
    t0 = sim.time
    max_incl = 0.0
    g = sim.ground_truth()
    while sim.time - t0 < timeout:
        cmd = pol.update(-g.pitch, g.yaw, g.position[1], g.position[0], sim.time, sim.joint_state().position[2])
        sim.command_tracks(cmd.left, cmd.right)
        sim.command_front(cmd.theta, cmd.elongation)
        sim.step(n)
        g = sim.ground_truth()
        max_incl = max(max_incl, abs(g.pitch))
        if g.tipped_over or g.position[0] > x_end:
            break
    return {"time": sim.time - t0, "steps_climbed": g.steps_climbed, "tipped_over": float(g.tipped_over),
            "max_inclination": max_incl, "x": g.position[0], "y": g.position[1], "z": g.position[2],
            "done": float(g.position[0] > x_end and not g.tipped_over),
            "tension_events": float(len(sim.tension.events) - events0)}


def run_descent(sim: object, speed: float = 0.15, timeout: float = 200.0, control_period: float = 0.05,
                beyond_first_riser: float = 0.5, **kw: float) -> dict[str, float]:
    """Drive a :class:`~b2p2_core.sim.engine.Simulation` down its stair with
    :class:`ScriptedDescender` (the robot starts on the top landing facing down).

    Stops when axle 1 is ``beyond_first_riser`` m past the bottom riser, on tipping over or at
    ``timeout`` s of simulated time. Returns figures of the run: steps descended (nosings above
    axle 1), the peak nose-down pitch (rad, REP 103 pitch > 0 facing down the stair) and pitch
    rate (rad/s, |body y angular velocity|).
    """
    assert isinstance(sim, Simulation)
    events0 = len(sim.tension.events)
    nos = sim.world.nosings()
    x_end = (nos[0, 0] if len(nos) else 0.0) - beyond_first_riser
    pol = ScriptedDescender(sim.robot, speed=speed, lateral=sim.world.robot_start[1],
                            heading=sim.world.robot_start[2], **kw)
    n = max(1, int(round(control_period / sim.params.time_step)))
    r = sim.robot.pulley_radius
    for _ in range(int(round(2.5 / control_period))):  # lower the front part first
        c0 = pol.update(sim.world.robot_start[2], sim.world.robot_start[1], sim.time,
                        sim.joint_state().position[2])
        sim.command_front(c0.theta, c0.elongation)
        sim.step(n)
    t0 = sim.time
    nose_down = rate = 0.0
    descended = 0
    g = sim.ground_truth()
    while sim.time - t0 < timeout:
        cmd = pol.update(g.yaw, g.position[1], sim.time, sim.joint_state().position[2])
        sim.command_tracks(cmd.left, cmd.right)
        sim.command_front(cmd.theta, cmd.elongation)
        sim.step(n)
        g = sim.ground_truth()
        nose_down = max(nose_down, g.pitch)
        rate = max(rate, abs(g.angular_velocity[1]))
        if len(nos):
            descended = max(descended, int(np.sum(nos[:, 1] > g.position[2] - 0.5 * r)))
        if g.tipped_over or g.position[0] < x_end:
            break
    return {"time": sim.time - t0, "steps_descended": descended, "tipped_over": float(g.tipped_over),
            "max_nose_down": nose_down, "max_pitch_rate": rate,
            "x": g.position[0], "y": g.position[1], "z": g.position[2],
            "done": float(g.position[0] < x_end and not g.tipped_over),
            "tension_events": float(len(sim.tension.events) - events0)}
