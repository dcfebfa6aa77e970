"""A small URDF model: parse b2p2_description's URDF, edit it, write it back (no ROS).

Only what B2P2's URDF and the simulation use: links with one inertial, box / cylinder
visuals and collisions (origin xyz rpy, material), joints (fixed, revolute, continuous,
prismatic) with origin, axis and limit, and the named materials. SI units (m, kg, kg m^2,
rad). Unknown geometry (meshes, spheres) is an error rather than silently dropped.

:func:`description_urdf_path` finds ``b2p2_description/urdf/b2p2.urdf`` the way
:func:`b2p2_core.robot.robot_yaml_path` finds the robot YAML: installed share directory
(AMENT_PREFIX_PATH) first, then this source checkout.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..package_files import package_file_candidates
from ..robot import DESCRIPTION_PACKAGE

URDF_RELATIVE = Path("urdf") / "b2p2.urdf"
Vec3 = tuple[float, float, float]
Inertia = tuple[float, float, float, float, float, float]  # ixx ixy ixz iyy iyz izz


@dataclass(frozen=True)
class InertialSpec:
    """Mass (kg), CoG in the link frame (m, no rotation), inertia about the CoG (kg m^2)."""

    mass: float
    cog: Vec3 = (0.0, 0.0, 0.0)
    inertia: Inertia = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Geometry:
    """A box (size x y z) or a cylinder (radius, length along its local z), posed in its link."""

    name: str
    kind: str  # "box" | "cylinder"
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    size: Vec3 = (0.0, 0.0, 0.0)  # box
    radius: float = 0.0           # cylinder
    length: float = 0.0           # cylinder
    material: str = ""            # visuals only


@dataclass(frozen=True)
class Link:
    name: str
    inertial: InertialSpec | None
    visuals: tuple[Geometry, ...] = ()
    collisions: tuple[Geometry, ...] = ()


@dataclass(frozen=True)
class Limit:
    """URDF <limit>: position (rad / m; None for continuous), effort (N m / N), velocity (rad/s, m/s)."""

    lower: float | None
    upper: float | None
    effort: float
    velocity: float


@dataclass(frozen=True)
class Joint:
    name: str
    type: str  # fixed | revolute | continuous | prismatic
    parent: str
    child: str
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3 = (1.0, 0.0, 0.0)
    limit: Limit | None = None


@dataclass(frozen=True)
class UrdfModel:
    """Links and joints in file order, the named materials (rgba)."""

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    materials: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)
    comment: str = ""

    def link(self, name: str) -> Link:
        for lk in self.links:
            if lk.name == name:
                return lk
        raise KeyError(f"no link {name!r} in URDF {self.name!r}")

    def joint(self, name: str) -> Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(f"no joint {name!r} in URDF {self.name!r}")

    def with_link(self, link: Link) -> UrdfModel:
        """The same model with ``link`` replacing the link of that name."""
        self.link(link.name)
        return replace(self, links=tuple(link if lk.name == link.name else lk for lk in self.links))

    def total_mass(self) -> float:
        return sum(lk.inertial.mass for lk in self.links if lk.inertial)


# ------------------------------------------------------------------ location
def description_urdf_candidates() -> list[Path]:
    """Installed share dirs (AMENT_PREFIX_PATH order), then this source checkout."""
    return package_file_candidates(DESCRIPTION_PACKAGE, URDF_RELATIVE)


def description_urdf_path() -> Path:
    """Path of b2p2_description's URDF (first existing candidate)."""
    for cand in description_urdf_candidates():
        if cand.is_file():
            return cand
    raise FileNotFoundError(f"cannot find {DESCRIPTION_PACKAGE}/{URDF_RELATIVE}: source the workspace "
                            "(AMENT_PREFIX_PATH) or run from a source checkout")


# ------------------------------------------------------------------- parsing
def _vec(text: str | None, default: Vec3 = (0.0, 0.0, 0.0)) -> Vec3:
    if text is None:
        return default
    v = tuple(float(x) for x in text.split())
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise ValueError(f"URDF: need 3 finite numbers, got {text!r}")
    return v  # type: ignore[return-value]


def _origin(el: ET.Element) -> tuple[Vec3, Vec3]:
    o = el.find("origin")
    return (_vec(None), _vec(None)) if o is None else (_vec(o.get("xyz")), _vec(o.get("rpy")))


def _geometry(el: ET.Element, link: str) -> Geometry:
    xyz, rpy = _origin(el)
    g = el.find("geometry")
    if g is None or len(g) != 1:
        raise ValueError(f"URDF link {link!r}: {el.tag} needs one geometry")
    shape = g[0]
    mat = el.find("material")
    common = dict(name=el.get("name", ""), xyz=xyz, rpy=rpy, material=mat.get("name", "") if mat is not None else "")
    if shape.tag == "box":
        return Geometry(kind="box", size=_vec(shape.get("size")), **common)  # type: ignore[arg-type]
    if shape.tag == "cylinder":
        return Geometry(kind="cylinder", radius=float(shape.get("radius", "nan")), length=float(shape.get("length", "nan")),
                        **common)  # type: ignore[arg-type]
    raise ValueError(f"URDF link {link!r}: unsupported geometry <{shape.tag}>")


def _inertial(el: ET.Element | None, link: str) -> InertialSpec | None:
    if el is None:
        return None
    xyz, rpy = _origin(el)
    if any(rpy):
        raise ValueError(f"URDF link {link!r}: rotated inertial frames are not supported")
    m = el.find("mass")
    i = el.find("inertia")
    if m is None or i is None:
        raise ValueError(f"URDF link {link!r}: inertial needs mass and inertia")
    inertia = tuple(float(i.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    return InertialSpec(float(m.get("value", "nan")), xyz, inertia)  # type: ignore[arg-type]


def parse_urdf(text: str) -> UrdfModel:
    """Parse URDF text into a :class:`UrdfModel` (file order kept)."""
    root = ET.fromstring(text)
    if root.tag != "robot":
        raise ValueError("URDF: root element must be <robot>")
    materials: dict[str, tuple[float, float, float, float]] = {}
    for m in root.findall("material"):
        c = m.find("color")
        if c is not None:
            rgba = tuple(float(x) for x in c.get("rgba", "").split())
            materials[m.get("name", "")] = rgba  # type: ignore[assignment]
    links = []
    for lk in root.findall("link"):
        name = lk.get("name", "")
        links.append(Link(name, _inertial(lk.find("inertial"), name),
                          tuple(_geometry(v, name) for v in lk.findall("visual")),
                          tuple(_geometry(c, name) for c in lk.findall("collision"))))
    joints = []
    for j in root.findall("joint"):
        xyz, rpy = _origin(j)
        p, c, a, lim = j.find("parent"), j.find("child"), j.find("axis"), j.find("limit")
        if p is None or c is None:
            raise ValueError(f"URDF joint {j.get('name')!r}: needs parent and child")
        limit = None
        if lim is not None:
            lo, up = lim.get("lower"), lim.get("upper")
            limit = Limit(None if lo is None else float(lo), None if up is None else float(up),
                          float(lim.get("effort", "0")), float(lim.get("velocity", "0")))
        joints.append(Joint(j.get("name", ""), j.get("type", ""), p.get("link", ""), c.get("link", ""), xyz, rpy,
                            _vec(a.get("xyz") if a is not None else None, (1.0, 0.0, 0.0)), limit))
    names = [lk.name for lk in links]
    if len(set(names)) != len(names):
        raise ValueError("URDF: duplicate link names")
    for j in joints:
        if j.parent not in names or j.child not in names:
            raise ValueError(f"URDF joint {j.name!r}: unknown parent/child link")
    return UrdfModel(root.get("name", ""), tuple(links), tuple(joints), materials)


def load_urdf(path: str | os.PathLike[str] | None = None) -> UrdfModel:
    """Parse a URDF file (default: :func:`description_urdf_path`)."""
    return parse_urdf(Path(path or description_urdf_path()).read_text(encoding="utf-8"))


# ------------------------------------------------------------------- writing
def _f(v: float) -> str:
    return f"{v:.9g}"


def _v(v: tuple[float, ...]) -> str:
    return " ".join(_f(x) for x in v)


def _geom_xml(tag: str, g: Geometry) -> str:
    name = f' name="{g.name}"' if g.name else ""
    shape = (f'<box size="{_v(g.size)}"/>' if g.kind == "box"
             else f'<cylinder radius="{_f(g.radius)}" length="{_f(g.length)}"/>')
    mat = f'<material name="{g.material}"/>' if tag == "visual" and g.material else ""
    return f'<{tag}{name}><origin xyz="{_v(g.xyz)}" rpy="{_v(g.rpy)}"/><geometry>{shape}</geometry>{mat}</{tag}>'


def to_urdf(model: UrdfModel) -> str:
    """URDF text of ``model`` (9 significant digits, one line per link / joint)."""
    out = ['<?xml version="1.0"?>\n']
    if model.comment:
        out.append(f"<!-- {model.comment} -->\n")
    out.append(f'<robot name="{model.name}">\n')
    for name, rgba in model.materials.items():
        out.append(f'<material name="{name}"><color rgba="{_v(rgba)}"/></material>\n')
    for lk in model.links:
        parts = [f'<link name="{lk.name}">']
        if lk.inertial is not None:
            i = lk.inertial
            ixx, ixy, ixz, iyy, iyz, izz = i.inertia
            parts.append(f'<inertial><origin xyz="{_v(i.cog)}"/><mass value="{_f(i.mass)}"/>'
                         f'<inertia ixx="{_f(ixx)}" ixy="{_f(ixy)}" ixz="{_f(ixz)}" '
                         f'iyy="{_f(iyy)}" iyz="{_f(iyz)}" izz="{_f(izz)}"/></inertial>')
        parts += [_geom_xml("visual", g) for g in lk.visuals]
        parts += [_geom_xml("collision", g) for g in lk.collisions]
        parts.append("</link>\n")
        out.append("".join(parts))
    for j in model.joints:
        s = (f'<joint name="{j.name}" type="{j.type}"><parent link="{j.parent}"/><child link="{j.child}"/>'
             f'<origin xyz="{_v(j.xyz)}" rpy="{_v(j.rpy)}"/>')
        if j.type != "fixed":
            s += f'<axis xyz="{_v(j.axis)}"/>'
        if j.limit is not None:
            lo = "" if j.limit.lower is None else f' lower="{_f(j.limit.lower)}"'
            up = "" if j.limit.upper is None else f' upper="{_f(j.limit.upper)}"'
            s += f'<limit{lo}{up} effort="{_f(j.limit.effort)}" velocity="{_f(j.limit.velocity)}"/>'
        out.append(s + "</joint>\n")
    out.append("</robot>\n")
    return "".join(out)
