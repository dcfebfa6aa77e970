"""Simulation parameters (b2p2_sim/config/physics.yaml), SI units.

Everything the physics model adds to the robot YAML lives here: step, solver, friction,
motor limits of the track elements, and the *mass model*: the thesis masses as they are
(``thesis``) or a named, documented calibration (``calibrated``). Nothing is hidden in
the code: :func:`sim_params_from_mapping` reads every field, unknown keys are errors.

A mass model's ``chassis_cog_offset`` is either ``robot`` (the robot YAML's
``model_calibration.chassis_cog_offset``, :attr:`b2p2_core.robot.Robot.chassis_cog_calibration`:
the calibration has one home, shared with the quasi-static stair simulator) or an explicit
``[x, y, z]`` in m (a user's override).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    from ..robot import Robot


@dataclass(frozen=True)
class MassModel:
    """A named mass distribution on top of the thesis's solids.

    The chassis (S1) CoG moves by :meth:`offset` (m, base_link axes), e.g. to stand for a
    battery pack placed low and forward; masses are unchanged so the total stays 8.315 kg.
    ``from_robot``: the offset is the robot YAML's calibration (``chassis_cog_offset: robot``
    in physics.yaml); otherwise it is ``chassis_cog_offset`` as given.
    """

    name: str = "thesis"
    chassis_cog_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    note: str = ""
    from_robot: bool = False

    def offset(self, robot: Robot) -> tuple[float, float, float]:
        """The S1 CoG offset this model applies to ``robot`` (m, base_link axes)."""
        return tuple(robot.chassis_cog_calibration) if self.from_robot else self.chassis_cog_offset  # type: ignore[return-value]


@dataclass(frozen=True)
class SimParams:
    """Physics and actuator parameters of the pybullet model."""

    time_step: float = 1.0 / 240.0          # s, physics step
    solver_iterations: int = 30              # constraint-solver iterations per step
    sub_steps: int = 0                       # pybullet numSubSteps (0: none)
    gravity: float = 9.81                    # m/s^2
    #: Coulomb μ of the belt surface; None ("robot" in physics.yaml): tan of the robot YAML's
    #: model_calibration.max_climb_angle, the steepest tangent the belt hauls along (grousers)
    track_friction: float | None = None
    track_lateral_scale: float = 0.05        # anisotropic friction: lateral μ = scale · μ while turning (skid steering)
    track_lateral_scale_straight: float = 0.6  # lateral μ scale with equal belt speeds (no turn asked)
    track_lateral_blend: float = 0.02        # m/s of belt-speed difference over which the scale goes from straight to turning
    body_friction: float = 0.3               # μ of the chassis / front-part bodies between the tracks
    world_friction: float = 1.0              # μ of the ground and the stairs (pybullet multiplies)
    element_mass: float = 0.04               # kg of each belt element (taken from its solid, total kept)
    track_force_limit: float = 150.0         # N, traction force limit of one belt element
    track_drag_force: float = 10.0          # N per element when not driven (disabled / derailed)
    track_accel_limit: float = 4.0           # m/s^2, belt acceleration of the drive motors
    front_force_gain: float = 1.0            # position gain of the θ servo (pybullet positionGain)
    body_clearance: float = 0.012            # m, chassis body collision box above the belt bottom
    #: m, deepest the slack belly (the chassis belt slab, axles 1-2) gives under a nosing, the
    #: belt's slack allowing (:func:`b2p2_core.tension.belly_hug_depth`); 0: a rigid belly;
    #: None ("robot"): the robot YAML's model_calibration.belly_hug_depth
    belly_max_depth: float | None = None
    #: m over which the hug depth tapers to 0 toward each pulley; None ("robot"): belly_hug_taper
    belly_taper: float | None = None
    belly_force: float = 10.0                # N per side pushing the slack belly out (belt pretension)
    mass_model: MassModel = field(default_factory=MassModel)
    mass_models: Mapping[str, MassModel] = field(default_factory=dict)

    def for_robot(self, robot: Robot) -> SimParams:
        """These parameters with every "robot" (None) value taken from the robot YAML's calibration."""
        return replace(self,
                       track_friction=math.tan(robot.max_climb_angle) if self.track_friction is None else self.track_friction,
                       belly_max_depth=robot.belly_hug_depth if self.belly_max_depth is None else self.belly_max_depth,
                       belly_taper=robot.belly_hug_taper if self.belly_taper is None else self.belly_taper)

    def with_mass_model(self, name: str) -> SimParams:
        """The same parameters with another named mass model."""
        if name not in self.mass_models:
            raise ValueError(f"unknown mass model {name!r}; known: {sorted(self.mass_models)}")
        return replace(self, mass_model=self.mass_models[name])


_SCALARS = {f.name for f in fields(SimParams)} - {"mass_model", "mass_models"}


def sim_params_from_mapping(data: Mapping[str, Any] | None) -> SimParams:
    """Build :class:`SimParams` from the mapping of physics.yaml."""
    data = dict(data or {})
    models: dict[str, MassModel] = {"thesis": MassModel()}
    for name, spec in (data.pop("mass_models", None) or {}).items():
        spec = dict(spec or {})
        unknown_keys = set(spec) - {"chassis_cog_offset", "note"}
        if unknown_keys:
            raise ValueError(f"mass model {name!r}: unknown keys {sorted(unknown_keys)}")
        raw = spec.get("chassis_cog_offset", (0.0, 0.0, 0.0))
        if raw == "robot":  # the robot YAML's model_calibration (one home for the calibration)
            models[str(name)] = MassModel(str(name), (0.0, 0.0, 0.0), str(spec.get("note", "")), from_robot=True)
            continue
        if isinstance(raw, str):
            raise ValueError(f"mass model {name!r}: chassis_cog_offset is 'robot' or [x, y, z] (m), got {raw!r}")
        off = tuple(float(v) for v in raw)
        if len(off) != 3 or not all(math.isfinite(v) for v in off):
            raise ValueError(f"mass model {name!r}: chassis_cog_offset needs 3 finite values")
        models[str(name)] = MassModel(str(name), off, str(spec.get("note", "")))  # type: ignore[arg-type]
    choice = str(data.pop("mass_model", "thesis"))
    unknown = set(data) - _SCALARS
    if unknown:
        raise ValueError(f"unknown physics parameters: {sorted(unknown)}")
    kw: dict[str, Any] = {}
    for k, v in data.items():
        default = getattr(SimParams, k)
        if default is None and v == "robot":  # the robot YAML's model_calibration (SimParams.for_robot)
            kw[k] = None
            continue
        kw[k] = int(v) if isinstance(default, int) else float(v)
    if choice not in models:
        raise ValueError(f"unknown mass_model {choice!r}; known: {sorted(models)}")
    p = SimParams(**kw, mass_model=models[choice], mass_models=models)
    if not 0 < p.time_step <= 0.02 or p.solver_iterations < 1:
        raise ValueError("need 0 < time_step <= 0.02 s and solver_iterations >= 1")
    return p


def default_physics_yaml() -> Path:
    """b2p2_sim/config/physics.yaml: installed share dir first, then this source checkout."""
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        cand = Path(prefix) / "share" / "b2p2_sim" / "config" / "physics.yaml"
        if cand.is_file():
            return cand
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent / "b2p2_sim" / "config" / "physics.yaml"
        if cand.is_file():
            return cand
    raise FileNotFoundError("cannot find b2p2_sim/config/physics.yaml")


def load_sim_params(path: str | Path | None = None, mass_model: str | None = None) -> SimParams:
    """Read physics.yaml (default :func:`default_physics_yaml`), optionally another mass model."""
    with open(path or default_physics_yaml(), encoding="utf-8") as fh:
        doc = yaml.safe_load(fh) or {}
    p = sim_params_from_mapping(doc)
    return p.with_mass_model(mass_model) if mass_model else p
