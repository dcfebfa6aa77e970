"""Named postures of the front part (b2p2_control/config/postures.yaml): front_joint θ in rad,
elongation_joint l in m, each checked against the robot's joint limits and track band."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .package_files import find_package_file
from .robot import Robot, load_robot
from .tension import perimeter_scalar, tensioned_elongation_scalar


@dataclass(frozen=True)
class Posture:
    name: str
    theta: float       # rad
    elongation: float  # m


def default_postures_path() -> Path:
    """b2p2_control/config/postures.yaml: installed share dir first, then this checkout."""
    found = find_package_file("b2p2_control", "config/postures.yaml")
    return found or Path(__file__).resolve().parents[2] / "b2p2_control" / "config" / "postures.yaml"


def postures_from_mapping(data: Mapping[str, Any], robot: Robot, source: str = "<mapping>") -> dict[str, Posture]:
    """The ``postures`` of a parsed postures YAML; ValueError naming a posture outside the
    joint limits or the track band [min_length, max_length]."""
    out: dict[str, Posture] = {}
    entries = data.get("postures") if isinstance(data, Mapping) else None
    if not isinstance(entries, Mapping) or not entries:
        raise ValueError(f"{source}: no 'postures' mapping")
    for name, spec in entries.items():
        try:
            theta = float(spec["theta"])
            el = spec.get("elongation", "tensioned")
            elongation = tensioned_elongation_scalar(robot, theta) if el == "tensioned" else float(el)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{source}: posture {name!r} needs theta (rad) and elongation (m or 'tensioned'): "
                             f"{exc}") from None
        p = Posture(str(name), theta, float(elongation))
        fr, ex = robot.front, robot.elongation
        if not (math.isfinite(theta) and fr.lower <= theta <= fr.upper and ex.lower <= p.elongation <= ex.upper):
            raise ValueError(f"{source}: posture {name!r} ({theta}, {p.elongation}) is outside the joint limits")
        perimeter = perimeter_scalar(robot, theta, p.elongation)
        if not robot.track_min_length <= perimeter <= robot.track_max_length:
            raise ValueError(f"{source}: posture {name!r} puts the track at {perimeter:.4f} m, outside "
                             f"[{robot.track_min_length:.4f}, {robot.track_max_length:.4f}]")
        out[p.name] = p
    return out


def load_postures(path: str | os.PathLike[str] | None = None, robot: Robot | None = None) -> dict[str, Posture]:
    """The named postures of ``path`` (default: the shipped file) for ``robot`` (default B2P2)."""
    p = Path(path) if path else default_postures_path()
    return postures_from_mapping(yaml.safe_load(p.read_text()), robot or load_robot(), str(p))
