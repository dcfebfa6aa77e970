"""The robot description, loaded from b2p2_description/config/b2p2.yaml.

One source of truth: the URDF, the models, the simulators and the nodes all read the
same YAML through :func:`load_robot`. All values are SI (m, kg, rad, s).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from .package_files import package_file_candidates

DESCRIPTION_PACKAGE = "b2p2_description"
ROBOT_YAML_RELATIVE = Path("config") / "b2p2.yaml"
ENV_OVERRIDE = "B2P2_ROBOT_YAML"


@dataclass(frozen=True)
class JointLimits:
    """Limits of one actuated joint: position (rad or m), velocity (/s), effort (N m or N)."""

    name: str
    lower: float
    upper: float
    velocity: float
    effort: float


@dataclass(frozen=True)
class Inertial:
    """Mass (kg), centre of gravity in the link frame (m), inertia about the CoG (kg m^2)."""

    mass: float
    cog: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]  # ixx ixy ixz iyy iyz izz


@dataclass(frozen=True)
class Robot:
    """B2P2's geometric, track and inertial parameters (see the YAML for sources)."""

    pulley_radius: float
    axle_1_2: float  # L1, m
    axle_2_3_min: float  # L2, m
    width: float
    body_height: float
    track_width: float
    track_gauge: float
    track_nominal_length: float  # K, m
    wheel_circumference: float  # D, m
    track_min_length: float  # L_min, m
    track_max_length: float  # L_max, m
    front: JointLimits
    elongation: JointLimits
    left_track_joint: str
    right_track_joint: str
    max_track_speed: float
    chassis: Inertial
    front_solid: Inertial
    extension: Inertial
    sensors: Mapping[str, Mapping[str, Any]]
    source: str
    #: Model calibration (YAML ``model_calibration.chassis_cog_offset``): m, base_link axes,
    #: added to the chassis CoG by the simulators; not part of the robot's data (URDF).
    chassis_cog_calibration: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: Model calibration (YAML ``model_calibration``), shared by both simulators: how deep a
    #: nosing may press into the slack belly span (axles 1-2), m (0: rigid), the length over
    #: which that depth tapers to 0 toward each pulley, m, and the steepest track tangent the
    #: belt hauls the robot along, rad (pybullet: the belt's μ = tan of it).
    belly_hug_depth: float = 0.0
    belly_hug_taper: float = 0.10
    max_climb_angle: float = math.radians(68.0)

    @property
    def total_mass(self) -> float:
        """Total mass of the three solids, kg."""
        return self.chassis.mass + self.front_solid.mass + self.extension.mass


def _share_candidates() -> list[Path]:
    """Where the description YAML may be: override, ament prefixes, then this checkout."""
    out: list[Path] = []
    override = os.environ.get(ENV_OVERRIDE)
    if override:
        out.append(Path(override))
    # installed share dirs, then the source checkout (<repo>/b2p2_description/config/b2p2.yaml)
    out += package_file_candidates(DESCRIPTION_PACKAGE, ROBOT_YAML_RELATIVE)
    return out


def robot_yaml_path() -> Path:
    """Path of the robot YAML that :func:`load_robot` reads by default."""
    for cand in _share_candidates():
        if cand.is_file():
            return cand
    raise FileNotFoundError(
        f"cannot find {DESCRIPTION_PACKAGE}/{ROBOT_YAML_RELATIVE}: set {ENV_OVERRIDE}, "
        "source the workspace (AMENT_PREFIX_PATH) or run from a source checkout"
    )


def _inertial(data: Mapping[str, Any], key: str) -> Inertial:
    cog = tuple(float(v) for v in data["centres_of_gravity"][key])
    inertia = tuple(float(v) for v in data["inertias"][key])
    if len(cog) != 3 or len(inertia) != 6:
        raise ValueError(f"inertial data of {key!r}: need 3 CoG and 6 inertia values")
    return Inertial(float(data["masses"][key]), cog, inertia)  # type: ignore[arg-type]


def _joint(data: Mapping[str, Any]) -> JointLimits:
    return JointLimits(
        name=str(data["name"]),
        lower=float(data["lower"]),
        upper=float(data["upper"]),
        velocity=float(data["velocity"]),
        effort=float(data["effort"]),
    )


def _offset(v: Any) -> tuple[float, float, float]:
    off = tuple(float(x) for x in v)
    if len(off) != 3 or not all(math.isfinite(x) for x in off):
        raise ValueError(f"model_calibration.chassis_cog_offset needs 3 finite values, got {v!r}")
    return off  # type: ignore[return-value]


def _calibration(cal: Mapping[str, Any]) -> dict[str, float]:
    """The model calibration's scalars (``model_calibration`` of the robot YAML), checked."""
    out = {}
    for key, lo, hi in (("belly_hug_depth", 0.0, 0.2), ("belly_hug_taper", 1e-3, 1.0), ("max_climb_angle", 0.0, math.pi / 2)):
        if key in cal:
            v = float(cal[key])
            if not lo <= v < hi or not math.isfinite(v):
                raise ValueError(f"model_calibration.{key} must be in [{lo}, {hi}), got {cal[key]!r}")
            out[key] = v
    return out


def robot_from_mapping(data: Mapping[str, Any], source: str = "<mapping>") -> Robot:
    """Build a :class:`Robot` from the parsed YAML, checking its consistency."""
    g, t, j = data["geometry"], data["track"], data["joints"]
    robot = Robot(
        **{name: float(g[name]) for name in ("pulley_radius", "axle_1_2", "axle_2_3_min", "width", "body_height",
                                              "track_width", "track_gauge")},
        **{f"track_{name}": float(t[name]) for name in ("nominal_length", "min_length", "max_length")},
        wheel_circumference=float(t["wheel_circumference"]),
        front=_joint(j["front"]),
        elongation=_joint(j["elongation"]),
        left_track_joint=str(j["tracks"]["left"]),
        right_track_joint=str(j["tracks"]["right"]),
        max_track_speed=float(j["tracks"]["max_speed"]),
        chassis=_inertial(data, "chassis"),
        front_solid=_inertial(data, "front"),
        extension=_inertial(data, "extension"),
        sensors=dict(data.get("sensors", {})),
        source=source,
        chassis_cog_calibration=_offset(data.get("model_calibration", {}).get("chassis_cog_offset", (0.0, 0.0, 0.0))),
        **_calibration(data.get("model_calibration", {})),
    )
    if not math.isclose(robot.wheel_circumference, 2 * math.pi * robot.pulley_radius, rel_tol=1e-9):
        raise ValueError("track.wheel_circumference must be 2 π geometry.pulley_radius")
    if not robot.track_min_length < robot.track_nominal_length < robot.track_max_length:
        raise ValueError("need track min_length < nominal_length < max_length")
    if not robot.elongation.lower < robot.elongation.upper:
        raise ValueError("elongation lower must be below upper")
    if not robot.front.lower < robot.front.upper:
        raise ValueError("front joint lower must be below upper")
    return robot


@lru_cache(maxsize=8)
def _load_cached(path: str) -> Robot:
    with open(path, encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    return robot_from_mapping(data, source=path)


def load_robot(path: str | os.PathLike[str] | None = None) -> Robot:
    """Load the robot description (default: :func:`robot_yaml_path`)."""
    return _load_cached(str(Path(path) if path is not None else robot_yaml_path()))
