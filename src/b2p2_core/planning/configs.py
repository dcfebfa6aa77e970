"""Named robot configurations: the planner's robots.yaml and B2P2 from its description.

How the thesis's 1-stage model maps to B2P2 (chapter 3 vs 4.23): wheel 1 = axle 1 (rear,
the origin of base_link), wheel 2 = axle 2 (the front-part hinge) at B = L1 along x, wheel 3
= axle 3 at axle 2 + (L2 + l)(cos θ, sin θ) in the chassis x-z plane. So q1 = θ (front_joint,
rad, > 0 lifts the front), q2 = L2 + l (elongation_joint l plus the minimum axle 2-3 distance,
m), B = L1 = 0.32 m, and the band is the belt's [min_length, max_length] minus the pulley
circumference D = 2πr (the thesis drops 2πR: all pulleys have the same radius). The tensioned
law l = f(θ) of b2p2_core.tension is the curve L = K - D inside that band.

Servo margin. The tension servo (b2p2_core.servo) keeps the perimeter in [L_min + m, L_max − m]
(m = perimeter_margin of b2p2_control/config/tension_servo.yaml, 0.5 mm) and aims its relaxed-mode
targets another TARGET_INSET·m inside; a planned waypoint closer to the belt limits would be
clamped there. So the b2p2 band is the belt band shrunk by (1 + TARGET_INSET)·m on each side
(:func:`servo_band_margin`): every planned (θ, l) path is then a sequence of servo set-points the
servo executes without a perimeter clamp (tests/core/test_planning_servo.py).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from b2p2_core.robot import load_robot
from b2p2_core.servo import TARGET_INSET, ServoConfig

from ..package_files import find_package_file
from .model import VgstvConfig

DEFAULT_EPSILON = 1.0 / 64


def tension_servo_yaml() -> Path | None:
    """b2p2_control/config/tension_servo.yaml: installed share (AMENT_PREFIX_PATH) or source checkout."""
    return find_package_file("b2p2_control", "config/tension_servo.yaml")


def servo_perimeter_margin(path: str | os.PathLike[str] | None = None) -> float:
    """perimeter_margin of the tension servo, m: from its shipped YAML (``path`` or
    :func:`tension_servo_yaml`), else the default of ``b2p2_core.servo.ServoConfig``."""
    p = Path(path) if path else tension_servo_yaml()
    if p is not None:
        with open(p, encoding="utf-8") as fh:
            data = yaml.safe_load(fh) or {}
        params = (data.get("tension_servo") or {}).get("ros__parameters") or {}
        if "perimeter_margin" in params:
            m = float(params["perimeter_margin"])
            if not (math.isfinite(m) and m >= 0.0):
                raise ValueError(f"{p}: perimeter_margin must be >= 0, got {m}")
            return m

    return ServoConfig().perimeter_margin


def servo_band_margin(perimeter_margin: float | None = None) -> float:
    """What the b2p2 band loses on each side, m: (1 + TARGET_INSET) · perimeter_margin (the servo's
    band edge plus the inset of its relaxed-mode targets)."""
    m = servo_perimeter_margin() if perimeter_margin is None else float(perimeter_margin)
    return (1.0 + TARGET_INSET) * m


def b2p2_config(robot=None, name: str = "b2p2", margin: float | None = None) -> VgstvConfig:
    """The 1-stage configuration of B2P2 from b2p2_description/config/b2p2.yaml, its band shrunk by
    ``margin`` on each side (m; default :func:`servo_band_margin`, 0 = the full belt band)."""
    if robot is None:
        robot = load_robot()
    d = robot.wheel_circumference
    m = servo_band_margin() if margin is None else float(margin)
    return VgstvConfig(
        stages=1, base_length=robot.axle_1_2,
        lower=(robot.front.lower, robot.axle_2_3_min + robot.elongation.lower),
        upper=(robot.front.upper, robot.axle_2_3_min + robot.elongation.upper),
        track_min=robot.track_min_length - d + m, track_max=robot.track_max_length - d - m, name=name,
        joint_names=(robot.front.name, robot.elongation.name), joint_offsets=(0.0, robot.axle_2_3_min),
        joint_velocities=(robot.front.velocity, robot.elongation.velocity),
        description=f"B2P2 (b2p2_description): q1 = θ, q2 = L2 + l, B = L1, band = belt limits − 2πr, "
                    f"shrunk by the servo's {m * 1e3:.3g} mm on each side")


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
    return find_package_file("b2p2_planning", "config/robots.yaml")


def load_robot_configs(path: str | os.PathLike[str] | None = None) -> dict[str, tuple[VgstvConfig, float]]:
    """All named configurations of a robots.yaml (default: :func:`default_robots_yaml`)."""
    p = Path(path) if path else default_robots_yaml()
    if p is None:
        return {"b2p2": (b2p2_config(), 1.0 / 256)}
    with open(p, encoding="utf-8") as fh:
        data = yaml.safe_load(fh) or {}
    robots = data.get("robots", data)
    return {str(k): config_from_mapping(str(k), v) for k, v in robots.items()}
