"""Named robot configurations: the planner's robots.yaml and B2P2 from its description.

How the thesis's 1-stage model maps to B2P2 (chapter 3 vs 4.23): wheel 1 = axle 1 (rear,
the origin of base_link), wheel 2 = axle 2 (the front-part hinge) at B = L1 along x, wheel 3
= axle 3 at axle 2 + (L2 + l)(cos θ, sin θ) in the chassis x-z plane. So q1 = θ (front_joint,
rad, > 0 lifts the front), q2 = L2 + l (elongation_joint l plus the minimum axle 2-3 distance,
m), B = L1 = 0.32 m, and the band is the belt's [min_length, max_length] minus the pulley
circumference D = 2πr (the thesis drops 2πR: all pulleys have the same radius). The tensioned
law l = f(θ) of b2p2_core.tension is the curve L = K - D inside that band.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Mapping

import yaml

from .model import VgstvConfig

DEFAULT_EPSILON = 1.0 / 64


def b2p2_config(robot=None, name: str = "b2p2") -> VgstvConfig:
    """The 1-stage configuration of B2P2 from b2p2_description/config/b2p2.yaml."""
    if robot is None:
        from b2p2_core.robot import load_robot

        robot = load_robot()
    d = robot.wheel_circumference
    return VgstvConfig(
        stages=1, base_length=robot.axle_1_2,
        lower=(robot.front.lower, robot.axle_2_3_min + robot.elongation.lower),
        upper=(robot.front.upper, robot.axle_2_3_min + robot.elongation.upper),
        track_min=robot.track_min_length - d, track_max=robot.track_max_length - d, name=name,
        joint_names=(robot.front.name, robot.elongation.name), joint_offsets=(0.0, robot.axle_2_3_min),
        joint_velocities=(robot.front.velocity, robot.elongation.velocity),
        description="B2P2 (b2p2_description): q1 = θ, q2 = L2 + l, B = L1, band = belt limits − 2πr")


def config_from_mapping(name: str, data: Mapping[str, Any]) -> tuple[VgstvConfig, float]:
    """One robots.yaml entry -> (configuration, default epsilon)."""
    eps = float(data.get("epsilon", DEFAULT_EPSILON))
    if data.get("from_description"):
        return b2p2_config(name=name), eps

    def num(v: Any) -> float:
        if isinstance(v, str):  # allow "pi", "-pi/2" in YAML
            return float(eval(v, {"__builtins__": {}}, {"pi": math.pi}))  # noqa: S307
        return float(v)

    track = [num(v) for v in data["track"]]
    n = int(data["stages"])
    return VgstvConfig(
        stages=n, base_length=num(data["base_length"]),
        lower=tuple(num(v) for v in data["lower"]), upper=tuple(num(v) for v in data["upper"]),
        track_min=track[0], track_max=track[1], name=name,
        joint_names=tuple(data.get("joint_names", ())), joint_offsets=tuple(num(v) for v in data.get("joint_offsets", ())),
        joint_velocities=tuple(num(v) for v in data.get("joint_velocities", ())),
        description=str(data.get("description", ""))), eps


def default_robots_yaml() -> Path | None:
    """b2p2_planning/config/robots.yaml: installed share (AMENT_PREFIX_PATH) or source checkout."""
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        p = Path(prefix) / "share" / "b2p2_planning" / "config" / "robots.yaml"
        if p.is_file():
            return p
    for parent in Path(__file__).resolve().parents:
        p = parent / "b2p2_planning" / "config" / "robots.yaml"
        if p.is_file():
            return p
    return None


def load_robot_configs(path: str | os.PathLike[str] | None = None) -> dict[str, tuple[VgstvConfig, float]]:
    """All named configurations of a robots.yaml (default: :func:`default_robots_yaml`)."""
    p = Path(path) if path else default_robots_yaml()
    if p is None:
        return {"b2p2": (b2p2_config(), 1.0 / 256)}
    with open(p, encoding="utf-8") as fh:
        data = yaml.safe_load(fh) or {}
    robots = data.get("robots", data)
    return {str(k): config_from_mapping(str(k), v) for k, v in robots.items()}
