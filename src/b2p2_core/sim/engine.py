"""The pybullet simulation of B2P2 (no ROS): robot model, world, motors, physics step.

Units SI; world frame ``odom`` (x forward, y left, z up, ground z = 0); robot frames as in
b2p2_description (base_link on axle 1). Usage::

    sim = Simulation(world=load_world("thesis_real"))
    sim.command_tracks(0.2, 0.2)          # belt speeds, m/s
    sim.command_front(theta=0.5)          # rad, position servo with its limits
    sim.step(240)                         # 1 s at 1/240 s
    js = sim.joint_state()                # encoders and joint positions
    gt = sim.ground_truth()               # pose, CoG, ZMP, contacts, margin, ...
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from ..robot import Robot, load_robot
from ..tension import belly_hug_depth, tensioned_elongation
from .ground_truth import GroundTruth, GroundTruthEstimator
from .model import SIDES, sim_model, write_sim_urdf
from .params import SimParams, load_sim_params
from .tension_monitor import TensionEvent, TensionMonitor
from .world import World, world_from_mapping

MODE_DISABLED, MODE_VELOCITY, MODE_POSITION, MODE_HOLD = 0, 1, 2, 3


class _Client(BulletClient):
    """BulletClient that binds each pybullet function once (its __getattr__ costs ~2 µs a call)."""

    def __getattr__(self, name: str):  # type: ignore[override]
        attr = super().__getattr__(name)
        if callable(attr):
            self.__dict__[name] = attr
        return attr


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


@dataclass
class MotorState:
    """One motor as the motor board sees it (MotorCommand modes, SI set-points)."""

    name: str
    mode: int = MODE_HOLD
    setpoint: float = 0.0
    velocity_limit: float = 0.0   # for MODE_POSITION; 0 = the motor's own limit
    hold_position: float = 0.0
    enabled: bool = True


@dataclass(frozen=True)
class JointState:
    """Encoders: names, positions (rad / m), velocities (rad/s, m/s), efforts (N m / N)."""

    names: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]

    def as_dict(self) -> dict[str, tuple[float, float, float]]:
        return {n: (p, v, e) for n, p, v, e in zip(self.names, self.position, self.velocity, self.effort)}


class Simulation:
    """B2P2 in a pybullet world; one instance owns one physics client."""

    def __init__(self, world: World | None = None, robot: Robot | None = None, params: SimParams | None = None,
                 gui: bool = False, theta0: float = 0.0, elongation0: float | None = None,
                 cache_dir: str | None = None) -> None:
        self.robot = robot or load_robot()
        self.params = (params or load_sim_params()).for_robot(self.robot)
        self.world = world or world_from_mapping({"name": "flat"})
        self.time = 0.0
        self.steps = 0
        self.client = _Client(connection_mode=pybullet.GUI if gui else pybullet.DIRECT)
        c = self.client
        if gui:
            c.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)
        p = self.params
        c.setGravity(0, 0, -p.gravity)
        c.setPhysicsEngineParameter(fixedTimeStep=p.time_step, numSolverIterations=p.solver_iterations,
                                    numSubSteps=p.sub_steps, deterministicOverlappingPairs=1,
                                    enableConeFriction=0)  # box friction: see the doc (anisotropy)
        self.world_bodies = self._build_world(self.world)
        self.model = sim_model(self.robot, self.params)   # description URDF + track model
        self.urdf_path = write_sim_urdf(self.model, cache_dir)
        r = self.robot
        l0 = float(elongation0) if elongation0 is not None else self._tensioned(theta0)
        x0, y0, yaw0 = self.world.robot_start
        z0 = self.world.height_at(x0) + r.pulley_radius + 0.003
        self.body = c.loadURDF(str(self.urdf_path), [x0, y0, z0], c.getQuaternionFromEuler([0, 0, yaw0]),
                               flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {"base_link": -1}
        for j in range(c.getNumJoints(self.body)):
            info = c.getJointInfo(self.body, j)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
        self.elements = list(self.model.elements)
        self._frames = self.model.frames()
        self._pulleys = {s: [self.joint_index[e.joint] for e in self.elements if e.side == s and e.kind == "pulley"]
                         for s in SIDES}
        self._slabs = {s: [self.joint_index[e.joint] for e in self.elements if e.side == s and e.kind == "slab"] for s in SIDES}
        self._all_slabs = self._slabs["left"] + self._slabs["right"]
        self.j_front = self.joint_index[r.front.name]
        self.j_elong = self.joint_index[r.elongation.name]
        self.j_track = {"left": self.joint_index[r.left_track_joint], "right": self.joint_index[r.right_track_joint]}
        self._element_links = [self.link_index[e.link] for e in self.elements]
        self._bellies = [self.joint_index[f"{s}_belly_joint"] for s in SIDES if f"{s}_belly_joint" in self.joint_index]
        self._belly_slabs = [self.joint_index[f"{s}_belt_chassis_joint"] for s in SIDES] if self._bellies else []
        self._belly_limit: dict[int, float] = {}
        self._set_dynamics()
        c.resetJointState(self.body, self.j_front, theta0)
        c.resetJointState(self.body, self.j_elong, l0)
        # Motors: belts (m/s set-points), θ (rad), l (m).
        self.motors = {
            r.left_track_joint: MotorState(r.left_track_joint, MODE_VELOCITY),
            r.right_track_joint: MotorState(r.right_track_joint, MODE_VELOCITY),
            r.front.name: MotorState(r.front.name, MODE_POSITION, theta0, hold_position=theta0),
            r.elongation.name: MotorState(r.elongation.name, MODE_POSITION, l0, hold_position=l0),
        }
        self.belt_speed = {"left": 0.0, "right": 0.0}   # m/s, the drive motors' actual speed
        self._locked = {"left": False, "right": False}   # belt at rest, held in position
        self._motor_cache: dict[str, tuple] = {}          # last motor settings sent to pybullet
        self._lateral_scale = -1.0
        self._base_inv: tuple | None = None
        self._lock_angles: dict[str, list[float]] = {"left": [], "right": []}
        self.track_travel = {"left": 0.0, "right": 0.0}  # m of belt driven (integrated)
        self.tension = TensionMonitor(r)
        self.tension.update(0.0, theta0, l0)
        self.pending_events: list[TensionEvent] = []
        self.gt = GroundTruthEstimator(self)
        self._start = (list(self.client.getBasePositionAndOrientation(self.body)[0]),
                       list(self.client.getBasePositionAndOrientation(self.body)[1]), theta0, l0)
        self._apply_motors()

    def reset_robot(self) -> None:
        """Put the robot back at its start pose, at rest (θ0, l0, motors as at start, monitor and
        ground-truth latches cleared). The simulated time goes on (the clock never runs back)."""
        c, r = self.client, self.robot
        pos, orn, theta0, l0 = self._start
        c.resetBasePositionAndOrientation(self.body, pos, orn)
        c.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])
        for j in range(c.getNumJoints(self.body)):
            c.resetJointState(self.body, j, 0.0, 0.0)
        c.resetJointState(self.body, self.j_front, theta0, 0.0)
        c.resetJointState(self.body, self.j_elong, l0, 0.0)
        for name, m in self.motors.items():
            track = name in (r.left_track_joint, r.right_track_joint)
            m.mode = MODE_VELOCITY if track else MODE_POSITION
            m.setpoint = 0.0 if track else (theta0 if name == r.front.name else l0)
            m.hold_position, m.velocity_limit, m.enabled = m.setpoint, 0.0, True
        self.belt_speed = {"left": 0.0, "right": 0.0}
        self._locked = {"left": False, "right": False}
        self._motor_cache.clear()
        self.track_travel = {"left": 0.0, "right": 0.0}
        self.tension = TensionMonitor(r)
        self.tension.update(self.time, theta0, l0)
        self.gt = GroundTruthEstimator(self)
        self._apply_motors()

    # ----------------------------------------------------------------- set-up
    def _tensioned(self, theta: float) -> float:
        lim = self.robot.elongation
        return float(np.clip(tensioned_elongation(self.robot, theta), lim.lower, lim.upper))

    def _build_world(self, world: World) -> list[int]:
        c, p = self.client, self.params
        mu = p.world_friction * world.ground_friction
        bodies = []
        plane = c.createCollisionShape(pybullet.GEOM_PLANE)
        bodies.append(c.createMultiBody(0, plane, -1, [0, 0, 0]))
        for b in world.boxes:
            half = [s / 2 for s in b.size]
            col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
            vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[0.7, 0.65, 0.55, 1])
            bodies.append(c.createMultiBody(0, col, vis, list(b.center)))
        for cy in world.cylinders:
            q = c.getQuaternionFromEuler([math.pi / 2, 0, 0])
            col = c.createCollisionShape(pybullet.GEOM_CYLINDER, radius=cy.radius, height=cy.length)
            vis = c.createVisualShape(pybullet.GEOM_CYLINDER, radius=cy.radius, length=cy.length, rgbaColor=[0.6, 0.6, 0.65, 1])
            bodies.append(c.createMultiBody(0, col, vis, [cy.x, 0, 0], q))
        for b in bodies:
            c.changeDynamics(b, -1, lateralFriction=mu, restitution=0.0)
        return bodies

    def _set_dynamics(self) -> None:
        c, p = self.client, self.params
        for name, j in self.link_index.items():
            el = any(e.link == name for e in self.elements)
            if el:
                c.changeDynamics(self.body, j, lateralFriction=p.track_friction, rollingFriction=0.0, spinningFriction=0.0,
                                 anisotropicFriction=[1.0, p.track_lateral_scale, 1.0], restitution=0.0,
                                 linearDamping=0.0, angularDamping=0.0, jointDamping=0.0)
            else:
                c.changeDynamics(self.body, j, lateralFriction=p.body_friction, restitution=0.0,
                                 linearDamping=0.0, angularDamping=0.0)
        # Free every default motor; ours are set each step.
        for j in range(c.getNumJoints(self.body)):
            c.setJointMotorControl2(self.body, j, pybullet.VELOCITY_CONTROL, force=0.0)
        # The slack belly: pushed out (to 0) by the belt's pretension, it gives under a larger load.
        for j in self._bellies:
            c.setJointMotorControl2(self.body, j, pybullet.POSITION_CONTROL, targetPosition=0.0, force=p.belly_force,
                                    positionGain=0.2, velocityGain=1.0)

    # --------------------------------------------------------------- commands
    def set_motor(self, name: str, mode: int, setpoint: float = 0.0, velocity_limit: float = 0.0) -> None:
        """Apply one MotorCommand (b2p2_msgs/MotorCommand semantics); NaN set-points are ignored."""
        if name not in self.motors:
            raise KeyError(f"unknown motor {name!r}")
        if not math.isfinite(setpoint) or not math.isfinite(velocity_limit):
            raise ValueError(f"non-finite set-point for {name}")
        m = self.motors[name]
        if mode == MODE_HOLD and m.mode != MODE_HOLD:
            m.hold_position = self._joint_pos(name)
        m.mode, m.setpoint, m.velocity_limit = int(mode), float(setpoint), max(0.0, float(velocity_limit))
        m.enabled = mode != MODE_DISABLED

    def command_tracks(self, left: float, right: float) -> None:
        """Belt speed set-points (m/s, > 0 forward), clipped to the motors' maximum."""
        self.set_motor(self.robot.left_track_joint, MODE_VELOCITY, left)
        self.set_motor(self.robot.right_track_joint, MODE_VELOCITY, right)

    def command_front(self, theta: float | None = None, elongation: float | None = None) -> None:
        """Position set-points of θ (rad) and l (m); None keeps the current one."""
        if theta is not None:
            self.set_motor(self.robot.front.name, MODE_POSITION, theta)
        if elongation is not None:
            self.set_motor(self.robot.elongation.name, MODE_POSITION, elongation)

    def _joint_pos(self, name: str) -> float:
        r = self.robot
        if name == r.left_track_joint:
            return self.track_travel["left"]
        if name == r.right_track_joint:
            return self.track_travel["right"]
        return float(self.client.getJointState(self.body, self.joint_index[name])[0])

    # ---------------------------------------------------------------- physics
    def _apply_motors(self) -> None:
        c, r, p = self.client, self.robot, self.params
        dt = p.time_step
        idx: list[int] = []
        vel: list[float] = []
        force: list[float] = []
        rad = r.pulley_radius
        for side, jn in (("left", r.left_track_joint), ("right", r.right_track_joint)):
            m = self.motors[jn]
            drive = m.enabled and not self.tension.derailed
            target = 0.0
            if drive and m.mode == MODE_VELOCITY:
                target = _clip(m.setpoint, -r.max_track_speed, r.max_track_speed)
            elif drive and m.mode == MODE_POSITION:  # belt travel set-point (m), rate-limited
                vlim = r.max_track_speed if m.velocity_limit <= 0 else min(m.velocity_limit, r.max_track_speed)
                target = _clip(2.0 * (m.setpoint - self.track_travel[side]), -vlim, vlim)
            v = self.belt_speed[side]
            dv = _clip(target - v, -p.track_accel_limit * dt, p.track_accel_limit * dt)
            v = v + dv if drive else 0.0
            self.belt_speed[side] = v
            f = p.track_force_limit if drive else p.track_drag_force  # undriven: gearbox / loose-belt drag
            # A driven belt at rest is held in position (the motor's position loop), which a
            # velocity motor alone would let creep: lock pulleys at their angle, slabs at 0.
            lock = drive and target == 0.0 and v == 0.0
            if lock and not self._locked[side]:
                self._lock_angles[side] = [st[0] for st in c.getJointStates(self.body, self._pulleys[side])]
            self._locked[side] = lock
            if lock:
                key = ("lock", side, f)
                if self._motor_cache.get(side) == key:
                    continue
                self._motor_cache[side] = key
                js = self._pulleys[side] + self._slabs[side]
                c.setJointMotorControlArray(self.body, js, pybullet.POSITION_CONTROL,
                                            targetPositions=self._lock_angles[side] + [0.0] * len(self._slabs[side]),
                                            forces=[f * rad] * len(self._pulleys[side]) + [f] * len(self._slabs[side]),
                                            positionGains=[0.3] * len(js), velocityGains=[1.0] * len(js))
                continue
            key = ("vel", v, f)
            if self._motor_cache.get(side) == key:
                continue
            self._motor_cache[side] = key
            for j in self._pulleys[side]:
                idx.append(j); vel.append(v / rad); force.append(f * rad)
            for j in self._slabs[side]:
                idx.append(j); vel.append(-v); force.append(f)
        if idx:
            c.setJointMotorControlArray(self.body, idx, pybullet.VELOCITY_CONTROL, targetVelocities=vel, forces=force)
        # Skid steering: box friction resists the lateral sliding of a turn too much, so the
        # lateral friction drops while a turn is asked (belt speeds differ) and is high otherwise.
        dv = abs(self.belt_speed["left"] - self.belt_speed["right"])
        straight = math.exp(-dv / p.track_lateral_blend)
        scale = p.track_lateral_scale + (p.track_lateral_scale_straight - p.track_lateral_scale) * straight
        if abs(scale - self._lateral_scale) > 0.01 or (scale != self._lateral_scale and dv == 0.0):
            self._lateral_scale = scale
            for j in self._element_links:
                c.changeDynamics(self.body, j, anisotropicFriction=[1.0, scale, 1.0])
        for name, j, lim in ((r.front.name, self.j_front, r.front), (r.elongation.name, self.j_elong, r.elongation)):
            m = self.motors[name]
            if m.mode == MODE_POSITION or m.mode == MODE_HOLD:
                tgt = _clip(m.setpoint if m.mode == MODE_POSITION else m.hold_position, lim.lower, lim.upper)
                vmax = lim.velocity if m.velocity_limit <= 0 else min(m.velocity_limit, lim.velocity)
                key: tuple = ("pos", tgt, vmax)
            elif m.mode == MODE_VELOCITY:
                key = ("vel", _clip(m.setpoint, -lim.velocity, lim.velocity))
            else:
                key = ("off",)
            if self._motor_cache.get(name) == key:
                continue
            self._motor_cache[name] = key
            if key[0] == "pos":
                c.setJointMotorControl2(self.body, j, pybullet.POSITION_CONTROL, targetPosition=key[1], force=lim.effort,
                                        maxVelocity=key[2], positionGain=0.2 * p.front_force_gain, velocityGain=1.0)
            elif key[0] == "vel":
                c.setJointMotorControl2(self.body, j, pybullet.VELOCITY_CONTROL, targetVelocity=key[1], force=lim.effort)
            else:
                # Disabled: the geared motor is not back-drivable below a holding effort (lead screw: self-locking).
                hold = lim.effort if name == r.elongation.name else 0.15 * lim.effort
                c.setJointMotorControl2(self.body, j, pybullet.VELOCITY_CONTROL, targetVelocity=0.0, force=hold)

    def step(self, n: int = 1) -> list[TensionEvent]:
        """Advance ``n`` physics steps; returns the tension events raised meanwhile."""
        c, body, dt = self.client, self.body, self.params.time_step
        events: list[TensionEvent] = []
        for _ in range(n):
            self._apply_motors()
            c.stepSimulation()
            self.steps += 1
            self.time = self.steps * dt
            # Endless belt: put every moving slab back at 0, keeping its velocity.
            slabs = [j for side in SIDES if not self._locked[side] for j in self._slabs[side]]
            if slabs:
                for j, st in zip(slabs, c.getJointStates(body, slabs)):
                    c.resetJointState(body, j, 0.0, st[1])
            th = c.getJointState(body, self.j_front)[0]
            el = c.getJointState(body, self.j_elong)[0]
            for side in SIDES:
                self.track_travel[side] += self.belt_speed[side] * dt
            evs = self.tension.update(self.time, th, el)
            if self._bellies:
                self._limit_bellies()
            if evs:
                events.extend(evs)
            self.gt.after_step()
        self.pending_events.extend(events)
        return events

    def _limit_bellies(self) -> None:
        """How far each belly may give: the hug depth (:func:`b2p2_core.tension.belly_hug_depth`)
        at the nosings it touches, from the belt's slack (m); unloaded, it is pushed out."""
        c, r, p = self.client, self.robot, self.params
        slack = r.track_nominal_length - self.tension.perimeter
        if not math.isfinite(slack):
            slack = 0.0
        inv = None
        for j, slab in zip(self._bellies, self._belly_slabs):
            depth = p.belly_max_depth
            for cp in c.getContactPoints(bodyA=self.body, linkIndexA=slab):
                if inv is None:
                    inv = c.invertTransform(*(v.tolist() for v in self.link_pose("base_link")))
                x = c.multiplyTransforms(*inv, cp[5], (0.0, 0.0, 0.0, 1.0))[0][0]  # along the chassis, m
                depth = min(depth, float(belly_hug_depth(r.axle_1_2, slack, x, p.belly_max_depth, p.belly_taper)))
            if abs(depth - self._belly_limit.get(j, -1.0)) < 2e-4:
                continue
            self._belly_limit[j] = depth
            c.changeDynamics(self.body, j, jointLowerLimit=0.0, jointUpperLimit=max(depth, 1e-6))

    # ---------------------------------------------------------------- readout
    def joint_state(self) -> JointState:
        """The four joints of the contract: tracks (drive-pulley rad, rad/s), θ (rad), l (m)."""
        c, r = self.client, self.robot
        names, pos, vel, eff = [], [], [], []
        for side, jn in (("left", r.left_track_joint), ("right", r.right_track_joint)):
            st = c.getJointState(self.body, self.j_track[side])
            names.append(jn); pos.append(float(st[0])); vel.append(float(st[1])); eff.append(float(st[3]))
        for jn, j in ((r.front.name, self.j_front), (r.elongation.name, self.j_elong)):
            st = c.getJointState(self.body, j)
            names.append(jn); pos.append(float(st[0])); vel.append(float(st[1])); eff.append(float(st[3]))
        return JointState(tuple(names), tuple(pos), tuple(vel), tuple(eff))

    def track_efforts(self) -> dict[str, float]:
        """Traction force the drive of each side delivers, N (sum over its elements)."""
        c, r = self.client, self.robot
        out = {}
        for side in SIDES:
            f = sum(abs(s[3]) for s in c.getJointStates(self.body, self._slabs[side]))
            f += sum(abs(s[3]) / r.pulley_radius for s in c.getJointStates(self.body, self._pulleys[side]))
            out[side] = f
        return out

    def link_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """URDF frame of a link in odom: (position m, quaternion xyzw). Any link of the
        description: the pure frames (base_footprint, sensor frames; not loaded in pybullet)
        through their joint's origin, a movable one (ir_support_joint) at its zero."""
        c = self.client
        if link not in self.link_index:
            joint = self._frames.get(link)
            if joint is None:
                raise KeyError(f"unknown link {link!r}")
            pos, orn = self.link_pose(joint.parent)
            pos, orn = c.multiplyTransforms(pos.tolist(), orn.tolist(), list(joint.xyz),
                                            c.getQuaternionFromEuler(list(joint.rpy)))
            return np.array(pos), np.array(orn)
        j = self.link_index[link]
        if j == -1:
            pos, orn = c.getBasePositionAndOrientation(self.body)
            if self._base_inv is None:  # base_link frame = inertial frame ∘ inverse(local inertial pose)
                info = c.getDynamicsInfo(self.body, -1)
                self._base_inv = c.invertTransform(info[3], info[4])
            pos, orn = c.multiplyTransforms(pos, orn, *self._base_inv)
        else:
            st = c.getLinkState(self.body, j, computeForwardKinematics=True)
            pos, orn = st[4], st[5]
        return np.array(pos), np.array(orn)

    def ground_truth(self) -> GroundTruth:
        return self.gt.compute()

    def close(self) -> None:
        try:
            self.client.disconnect()
        except Exception:  # noqa: BLE001 - already gone
            pass

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
