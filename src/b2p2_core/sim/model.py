"""The simulation model of B2P2: a URDF generated from the robot YAML for pybullet.

Frames and joints are those of b2p2_description (base_link on axle 1, front_joint θ at
axle 2 with axis -y, elongation_joint l along the front part, extension_link at axle 2 + l
whose pulley, axle 3, is at x = L2). The tracks are what this model adds. Each track is
an *endless-belt model* made of six driven elements per side:

- three pulleys (cylinders of radius r on axles 1, 2, 3), revolute joints turning at v/r;
  pulley 1 is ``left_track_joint`` / ``right_track_joint``, the encoder of the real robot;
- three belt slabs (boxes of height 2 r, as wide as the track) between the pulleys, on the
  chassis (axle 1 -> 2), on the front part (axle 2 -> 2 + L2) and on the extension
  (axle 2 + l -> axle 3), each on a prismatic joint along its solid that slides at -v:
  the slab's lower face moves backwards like the belt under the robot. After every step
  the simulator puts each slab back to 0 keeping its velocity (the belt is endless), so a
  slab is never more than v·dt away from its place.

Contacts therefore see the belt's surface velocity and pybullet's own friction solver
drives the robot (implicitly, no explicit traction law). 14 joints and 14 collision
links instead of the ~70 rollers a roller model needs. Known approximations: the upper
faces of the slabs move backwards (the real upper belt moves forwards; it only matters
upside down), and for θ < 0 the closing belt between pulleys 3 and 1 has no geometry.
The element masses are taken from their solid so the total and the CoG of each solid
stay those of the robot YAML (plus the chosen mass model's offset).
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..robot import Robot
from .params import SimParams

SIDES = ("left", "right")


@dataclass(frozen=True)
class Element:
    """One driven belt element: joint name, parent link, kind, position (m) in the parent."""

    joint: str
    link: str
    parent: str
    kind: str  # "pulley" or "slab"
    side: str
    xyz: tuple[float, float, float]


def _f(v: float) -> str:
    return f"{v:.9g}"


def _v(v: tuple[float, ...]) -> str:
    return " ".join(_f(x) for x in v)


def _inertial(mass: float, cog: tuple[float, float, float], inertia: tuple[float, ...]) -> str:
    ixx, ixy, ixz, iyy, iyz, izz = inertia
    return (f'<inertial><origin xyz="{_v(cog)}"/><mass value="{_f(mass)}"/>'
            f'<inertia ixx="{_f(ixx)}" ixy="{_f(ixy)}" ixz="{_f(ixz)}" iyy="{_f(iyy)}" iyz="{_f(iyz)}" izz="{_f(izz)}"/></inertial>')


def _box_inertia(m: float, sx: float, sy: float, sz: float) -> tuple[float, ...]:
    return (m * (sy * sy + sz * sz) / 12, 0.0, 0.0, m * (sx * sx + sz * sz) / 12, 0.0, m * (sx * sx + sy * sy) / 12)


def _geom_box(xyz: tuple[float, float, float], size: tuple[float, float, float], material: str, collide: bool) -> str:
    g = f'<origin xyz="{_v(xyz)}"/><geometry><box size="{_v(size)}"/></geometry>'
    out = f'<visual>{g}<material name="{material}"/></visual>'
    return out + (f"<collision>{g}</collision>" if collide else "")


def _geom_cyl(r: float, w: float, material: str) -> str:
    g = f'<origin xyz="0 0 0" rpy="{_f(math.pi / 2)} 0 0"/><geometry><cylinder radius="{_f(r)}" length="{_f(w)}"/></geometry>'
    return f'<visual>{g}<material name="{material}"/></visual><collision>{g}</collision>'


def elements(robot: Robot) -> list[Element]:
    """The 12 driven belt elements (6 per side) in URDF order."""
    g2, l1, l2 = robot.track_gauge / 2, robot.axle_1_2, robot.axle_2_3_min
    out: list[Element] = []
    for side, y in (("left", g2), ("right", -g2)):
        tj = robot.left_track_joint if side == "left" else robot.right_track_joint
        out += [
            Element(tj, f"{side}_pulley_1_link", "base_link", "pulley", side, (0.0, y, 0.0)),
            Element(f"{side}_pulley_2_joint", f"{side}_pulley_2_link", "base_link", "pulley", side, (l1, y, 0.0)),
            Element(f"{side}_belt_chassis_joint", f"{side}_belt_chassis_link", "base_link", "slab", side, (0.0, y, 0.0)),
            Element(f"{side}_belt_front_joint", f"{side}_belt_front_link", "front_link", "slab", side, (0.0, y, 0.0)),
            Element(f"{side}_belt_extension_joint", f"{side}_belt_extension_link", "extension_link", "slab", side, (0.0, y, 0.0)),
            Element(f"{side}_pulley_3_joint", f"{side}_pulley_3_link", "extension_link", "pulley", side, (l2, y, 0.0)),
        ]
    return out


def _slab_length(robot: Robot, el: Element) -> float:
    return robot.axle_1_2 if el.parent == "base_link" else robot.axle_2_3_min


def sim_urdf(robot: Robot, params: SimParams) -> str:
    """URDF text of the simulation model (see the module docstring)."""
    r, tw, m_e = robot.pulley_radius, robot.track_width, params.element_mass
    l1, l2 = robot.axle_1_2, robot.axle_2_3_min
    els = elements(robot)
    # Per solid: subtract the elements' masses so that mass and CoG of the solid are kept.
    solids = {"base_link": robot.chassis, "front_link": robot.front_solid, "extension_link": robot.extension}
    off = params.mass_model.chassis_cog_offset
    parts = ['<?xml version="1.0"?>\n<!-- Generated by b2p2_core.sim.model from the robot YAML and physics.yaml. -->\n',
             '<robot name="b2p2_sim">\n',
             '<material name="body"><color rgba="0.25 0.3 0.35 1"/></material>',
             '<material name="front"><color rgba="0.8 0.45 0.1 1"/></material>',
             '<material name="rubber"><color rgba="0.08 0.08 0.08 1"/></material>\n']
    inner_w = robot.width - 2 * tw
    body_h = robot.body_height - 2 * params.body_clearance
    for link, solid in solids.items():
        cog = list(solid.cog)
        if link == "base_link":
            cog = [c + o for c, o in zip(cog, off)]
        mine = [e for e in els if e.parent == link]
        m_rest = solid.mass - m_e * len(mine)
        if m_rest <= 0:
            raise ValueError("element_mass too large for the solids")
        # CoG of each element: pulleys at their axle, slabs at mid-length.
        moment = [solid.mass * c for c in cog]
        for e in mine:
            ex = e.xyz[0] + (_slab_length(robot, e) / 2 if e.kind == "slab" else 0.0)
            for i, c in enumerate((ex, e.xyz[1], e.xyz[2])):
                moment[i] -= m_e * c
        rest_cog = tuple(mo / m_rest for mo in moment)
        parts.append(f'<link name="{link}">{_inertial(m_rest, rest_cog, solid.inertia)}')  # type: ignore[arg-type]
        if link == "base_link":
            parts.append(_geom_box((l1 / 2, 0, 0), (l1, inner_w, body_h), "body", True))
        elif link == "front_link":
            parts.append(_geom_box((l2 / 2, 0, 0), (l2, inner_w, 0.6 * body_h), "front", True))
        else:
            parts.append(_geom_box((l2 / 2, 0, 0), (l2, inner_w - 0.04, 0.4 * body_h), "front", False))
        parts.append("</link>\n")
    fr, el = robot.front, robot.elongation
    parts.append(f'<joint name="{fr.name}" type="revolute"><parent link="base_link"/><child link="front_link"/>'
                 f'<origin xyz="{_f(l1)} 0 0"/><axis xyz="0 -1 0"/>'
                 f'<limit lower="{_f(fr.lower)}" upper="{_f(fr.upper)}" effort="{_f(fr.effort)}" velocity="{_f(fr.velocity)}"/></joint>\n')
    parts.append(f'<joint name="{el.name}" type="prismatic"><parent link="front_link"/><child link="extension_link"/>'
                 f'<origin xyz="0 0 0"/><axis xyz="1 0 0"/>'
                 f'<limit lower="{_f(el.lower)}" upper="{_f(el.upper)}" effort="{_f(el.effort)}" velocity="{_f(el.velocity)}"/></joint>\n')
    vmax = robot.max_track_speed
    for e in els:
        if e.kind == "pulley":
            i_ax = 0.5 * m_e * r * r
            i_t = m_e * (3 * r * r + tw * tw) / 12
            parts.append(f'<link name="{e.link}">{_inertial(m_e, (0, 0, 0), (i_t, 0, 0, i_ax, 0, i_t))}{_geom_cyl(r, tw, "rubber")}</link>\n')
            parts.append(f'<joint name="{e.joint}" type="continuous"><parent link="{e.parent}"/><child link="{e.link}"/>'
                         f'<origin xyz="{_v(e.xyz)}"/><axis xyz="0 1 0"/><limit effort="{_f(params.track_force_limit * r)}" velocity="{_f(vmax / r)}"/></joint>\n')
        else:
            length = _slab_length(robot, e)
            size = (length, tw, 2 * r)
            parts.append(f'<link name="{e.link}">{_inertial(m_e, (length / 2, 0, 0), _box_inertia(m_e, *size))}'
                         f'{_geom_box((length / 2, 0, 0), size, "rubber", True)}</link>\n')
            # Travel far beyond need: the simulator re-centres the slab after every step.
            parts.append(f'<joint name="{e.joint}" type="prismatic"><parent link="{e.parent}"/><child link="{e.link}"/>'
                         f'<origin xyz="{_v(e.xyz)}"/><axis xyz="1 0 0"/>'
                         f'<limit lower="-1000" upper="1000" effort="{_f(params.track_force_limit)}" velocity="{_f(vmax)}"/></joint>\n')
    parts.append("</robot>\n")
    return "".join(parts)


def write_sim_urdf(robot: Robot, params: SimParams, directory: str | os.PathLike[str] | None = None) -> Path:
    """Write the URDF into a cache directory (content-addressed name), return its path."""
    text = sim_urdf(robot, params)
    d = Path(directory) if directory else Path(os.environ.get("B2P2_SIM_CACHE", Path(tempfile.gettempdir()) / "b2p2_sim_cache"))
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"b2p2_sim_{hashlib.sha1(text.encode()).hexdigest()[:12]}.urdf"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    return path
