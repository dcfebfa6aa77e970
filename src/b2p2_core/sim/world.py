"""Worlds of the simulator, described in YAML (b2p2_sim/config/worlds/*.yaml).

World frame ``odom``: x forward along the robot's travel, z up, ground at z = 0.
A world is the ground plus a list of obstacles::

    name: thesis_real
    ground_friction: 1.0          # optional, multiplies the physics world_friction
    robot_start: {x: 0.0, y: 0.0, yaw: 0.0}   # base_link (axle 1) on the ground, m, rad (default 0,
                                  # or the first stair's start: top, see below)
                                  # (the nose is 0.71 m ahead of axle 1 at θ = 0, l = 0.10 m)
    obstacles:
      - {type: stair, stair: thesis_real, x: 0.0}       # a named stair, a spec "10x0.2x0.25",
                                                        # or an inline stair mapping (stairs.py)
      - {type: stair, stair: 10x0.2x0.25, walls: true}  # a stairwell: a wall on each side
      - {type: curb, height: 0.20, x: 1.0, depth: 2.0}  # one step of height m, depth m
      - {type: bumper, radius: 0.15, x: 2.0}            # half cylinder across the path (§3.1.2.1)
      - {type: box, center: [x, y, z], size: [sx, sy, sz]}

A stair's x is where its profile starts (its first riser stands at x + approach, the
format of b2p2_core.stairs). The thesis does not give the bumper's size: the default
radius, 0.15 m, is chosen (a sheet-metal half cylinder a little higher than the chassis).
``walls: true`` puts the stair in a stairwell, as the indoor stair of the thesis's test
(§5.7): a wall ``WALL_THICKNESS`` thick on each side, against the treads' edges (``width``
apart), from ``WALL_BEHIND`` m behind the stair's x to the end of its top landing and
``WALL_ABOVE`` m higher than the top. The lateral range finders see them.

A stair whose ``start`` is ``top`` (b2p2_core.stairs) puts the robot, when the world gives
no ``robot_start``, on its top landing facing down the stair (yaw π): axle 1 ``TOP_START`` m
behind the top nosing, or nearer if the landing is shorter (:func:`stair_start`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..package_files import find_package_file
from ..stairs import NAMED_STAIRS, Stair, Step, parse_stair_spec, stair_from_mapping

DEFAULT_BUMPER_RADIUS = 0.15
WALL_THICKNESS = 0.05  # m
WALL_BEHIND = 1.0      # m of wall behind a stair's x (beside a robot starting there)
WALL_ABOVE = 1.0       # m of wall above a stair's top
TOP_START = 1.0        # m from the top nosing back to axle 1 of a robot starting on the top landing


def stair_start(x0: float, stair: Stair) -> tuple[float, float]:
    """Axle 1's x (m) and the yaw (rad) of a robot starting on ``stair`` (placed at ``x0``):
    x0 facing up the stair (``start: bottom``), or on the top landing facing down (``top``),
    ``TOP_START`` behind the top nosing and at least 0.1 m inside the landing's end."""
    if stair.start != "top" or not stair.steps:
        return x0, 0.0
    nosing = x0 + float(stair.nosings()[-1, 0])
    return min(nosing + TOP_START, x0 + stair.length - 0.1), math.pi


@dataclass(frozen=True)
class HalfCylinder:
    """Axis along y at height 0, x position of the axis (m), radius (m), length (m)."""

    x: float
    radius: float
    length: float = 1.2


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the world frame: centre and size (m)."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]


@dataclass(frozen=True)
class World:
    """What the simulator builds: the obstacles, the stairs among them, the robot's start pose
    (x, y in m, yaw in rad) and the ground's friction coefficient."""

    name: str
    boxes: tuple[Box, ...] = ()
    cylinders: tuple[HalfCylinder, ...] = ()
    stairs: tuple[tuple[float, Stair], ...] = ()    # (x offset, stair)
    robot_start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y, yaw
    ground_friction: float = 1.0
    source: str = ""

    def nosings(self) -> np.ndarray:
        """(n, 2) nosings (x, z) of all stairs and curbs in odom, sorted by x."""
        pts = [st.nosings() + np.array([x0, 0.0]) for x0, st in self.stairs]
        if not pts:
            return np.zeros((0, 2))
        a = np.concatenate(pts)
        return a[np.argsort(a[:, 0])]

    def height_at(self, x: float) -> float:
        """Ground height (m) under x along y = 0 (stairs and curbs only)."""
        h = 0.0
        for x0, st in self.stairs:
            if x0 <= x <= x0 + st.length:
                h = max(h, float(st.height_at(x - x0)))
        return h


def _stair_boxes(x0: float, stair: Stair) -> list[Box]:
    """One column per tread (from z = 0 to the tread) and one for the top landing."""
    out: list[Box] = []
    w = stair.width
    x, z = x0 + stair.approach, 0.0
    for i, s in enumerate(stair.steps):
        z += s.rise
        length = s.run + s.landing
        if i == len(stair.steps) - 1:
            length += stair.top
        if z > 0:
            out.append(Box((x + length / 2, 0.0, z / 2), (length, w, z)))
        x += s.run + s.landing
    return out


def _wall_boxes(x0: float, stair: Stair) -> list[Box]:
    """The two walls of a stairwell (see the module docstring)."""
    x_from, x_to = x0 - WALL_BEHIND, x0 + stair.length
    h = stair.height + WALL_ABOVE
    y = 0.5 * stair.width + 0.5 * WALL_THICKNESS
    return [Box((0.5 * (x_from + x_to), side * y, 0.5 * h), (x_to - x_from, WALL_THICKNESS, h)) for side in (1, -1)]


def _stair_of(spec: Any) -> Stair:
    if isinstance(spec, Mapping):
        return stair_from_mapping(spec)
    if isinstance(spec, str):
        return parse_stair_spec(spec)
    raise ValueError(f"stair must be a name, a spec string or a mapping, got {spec!r}")


def world_from_mapping(data: Mapping[str, Any], source: str = "<mapping>") -> World:
    """Build a :class:`World` (see the module docstring)."""
    if not isinstance(data, Mapping):
        raise ValueError("a world must be a mapping")
    boxes: list[Box] = []
    cyls: list[HalfCylinder] = []
    stairs: list[tuple[float, Stair]] = []
    for ob in data.get("obstacles", []) or []:
        kind = ob.get("type")
        if kind == "stair":
            st = _stair_of(ob.get("stair"))
            x0 = float(ob.get("x", 0.0))
            stairs.append((x0, st))
            boxes += _stair_boxes(x0, st)
            walls = ob.get("walls", False)
            if not isinstance(walls, bool):
                raise ValueError(f"stair walls must be true or false, got {walls!r}")
            if walls:
                boxes += _wall_boxes(x0, st)
        elif kind == "curb":
            h, depth = float(ob.get("height", 0.20)), float(ob.get("depth", 2.0))
            st = Stair(steps=(Step(h, depth),), approach=0.0, top=0.0, width=float(ob.get("width", 1.2)), name="curb")
            x0 = float(ob.get("x", 1.0))
            stairs.append((x0, st))
            boxes += _stair_boxes(x0, st)
        elif kind == "bumper":
            cyl = HalfCylinder(float(ob.get("x", 1.5)), float(ob.get("radius", DEFAULT_BUMPER_RADIUS)),
                               float(ob.get("length", 1.2)))
            if not (math.isfinite(cyl.x) and cyl.radius > 0 and cyl.length > 0):
                raise ValueError(f"bumper needs a finite x and positive radius and length: {ob}")
            cyls.append(cyl)
        elif kind == "box":
            c = tuple(float(v) for v in ob["center"])
            s = tuple(float(v) for v in ob["size"])
            if len(c) != 3 or len(s) != 3 or min(s) <= 0:
                raise ValueError(f"box needs center [x,y,z] and positive size [sx,sy,sz]: {ob}")
            boxes.append(Box(c, s))  # type: ignore[arg-type]
        else:
            raise ValueError(f"unknown obstacle type {kind!r} (stair, curb, bumper, box)")
    rs = data.get("robot_start", {}) or {}
    if "robot_start" not in data and stairs and stairs[0][1].start == "top":
        x_s, yaw_s = stair_start(*stairs[0])
        rs = {"x": x_s, "yaw": yaw_s}
    return World(
        name=str(data.get("name", Path(source).stem if source else "world")),
        boxes=tuple(boxes), cylinders=tuple(cyls), stairs=tuple(stairs),
        robot_start=(float(rs.get("x", 0.0)), float(rs.get("y", 0.0)), float(rs.get("yaw", 0.0))),
        ground_friction=float(data.get("ground_friction", 1.0)),
        source=source,
    )


def stair_world_mapping(stair: Stair, walls: bool = True, start_y: float = 0.0, start_yaw: float = 0.0) -> dict:
    """The world of one stair (for :func:`world_from_mapping` or a world YAML): in a stairwell
    (``walls``), the robot where the stair starts it (:func:`stair_start`: x = 0 facing up, or on
    the top landing facing down), ``start_y`` m to the left of the stair's axis, turned by
    ``start_yaw`` rad more."""
    x_s, yaw_s = stair_start(0.0, stair)
    return {"name": stair.name or "stair",
            "robot_start": {"x": x_s, "y": float(start_y), "yaw": float(yaw_s + start_yaw)},
            "obstacles": [{"type": "stair", "stair": stair.to_mapping(), "walls": walls}]}


def worlds_dir() -> Path:
    """b2p2_sim/config/worlds: installed share dir first, then this source checkout."""
    found = find_package_file("b2p2_sim", "config/worlds", directory=True)
    if found is None:
        raise FileNotFoundError("cannot find b2p2_sim/config/worlds")
    return found


def load_world(spec: str | Path) -> World:
    """A world by file path, by name (worlds/<name>.yaml), or a stair name/spec on flat ground."""
    p = Path(spec)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        with open(p, encoding="utf-8") as fh:
            return world_from_mapping(yaml.safe_load(fh), str(p))
    try:
        cand = worlds_dir() / f"{spec}.yaml"
        if cand.is_file():
            return load_world(cand)
    except FileNotFoundError:
        pass
    if str(spec) in NAMED_STAIRS or "x" in str(spec):
        st = parse_stair_spec(str(spec))
        return world_from_mapping({"name": str(spec), "obstacles": [{"type": "stair", "stair": str(spec)}]}, str(spec)) \
            if st is not None else World(str(spec))
    raise ValueError(f"unknown world {spec!r}: a YAML path, a name in worlds/, or a stair spec like 10x0.20x0.25")
