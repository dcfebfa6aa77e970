"""The simulation model of B2P2: b2p2_description's URDF plus the track model, for pybullet.

:func:`sim_model` parses the description URDF (``b2p2_description/urdf/b2p2.urdf``, found
next to the robot YAML the :class:`~b2p2_core.robot.Robot` was loaded from: installed share
directory or source tree) and keeps every one of its links and joints with their names,
types, origins, axes, limits, inertia tensors and geometry: base_link on axle 1,
front_joint θ at axle 2 with axis -y, elongation_joint l along the front part,
extension_link at axle 2 + l with pulley 3 at x = L2, the drive pulleys on
left/right_track_joint (the encoders), base_footprint and the massless sensor frames.

What the simulation adds on top is the *endless-belt track model*, six driven elements
per side:

- three pulleys on axles 1, 2, 3, revolute, turning at v/r. Pulley 1 is the description's
  drive pulley link (``left_sprocket_link`` on ``left_track_joint``); pulleys 2 and 3 are
  the description's idler cylinders (``left_pulley_2`` on base_link, ``left_pulley_3`` on
  extension_link) moved onto links of their own (``left_pulley_2_link`` …) so that their
  surface moves with the belt;
- three belt slabs (boxes of height 2 r, one track wide) between the pulleys, on the
  chassis (axle 1 -> 2), on the front part (axle 2 -> 2 + L2) and on the extension
  (axle 2 + l -> axle 3), each on a prismatic joint along its solid that slides at -v:
  the slab's lower face moves backwards like the belt under the robot. After every step
  the simulator puts each slab back to 0 keeping its velocity (the belt is endless).

and two collision boxes: the description's chassis and front-part bodies are visuals only;
the simulation gives them collision boxes (the visual box, its height reduced so the
chassis box stays ``body_clearance`` inside the belt's lower line; the front box in the
same proportion) so that a nosing between the tracks hits the body. The extension body
has no collision box (as before: it slides inside the front part and the belts).

Masses. Every element weighs ``element_mass`` (physics.yaml); it is taken from the solid
that carries it (the drive pulley, 0.005 kg in the description, is topped up from
base_link), so each solid (S1 = base_link + drive pulleys, S2 = front_link,
S3 = extension_link, each with its elements) keeps the description's mass and CoG and the
total stays 8.315283 kg. The solids' inertia tensors are the description's. The mass
model's chassis offset (``calibrated``: the robot YAML's ``model_calibration``, see
:mod:`b2p2_core.sim.params`) moves the S1 CoG, nothing else.

Known approximations (unchanged): the upper faces of the slabs move backwards (the real
upper belt moves forwards; it only matters upside down), for θ < 0 the closing belt
between pulleys 3 and 1 has no geometry, and the inertia tensors of the solids are not
reduced by the elements taken from them (0.24 kg of 6.36 kg on S1).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from ..description import urdf as generate
from ..robot import Robot
from .params import SimParams
from .urdf import Geometry, InertialSpec, Joint, Limit, Link, UrdfModel, Vec3, load_urdf, parse_urdf, to_urdf

SIDES = ("left", "right")
SOLIDS = ("base_link", "front_link", "extension_link")  # S1, S2, S3 of Appendix B.3
#: kg of each slack-belly carrier (the link the chassis slab rides on), taken from base_link
BELLY_CARRIER_MASS = 0.01


@dataclass(frozen=True)
class Element:
    """One driven belt element: joint name, link, parent link, kind, side, position (m) in
    the parent, and the mass (kg) taken from the parent solid to make it weigh element_mass."""

    joint: str
    link: str
    parent: str
    kind: str  # "pulley" or "slab"
    side: str
    xyz: tuple[float, float, float]
    taken: float = 0.0
    length: float = 0.0  # slabs: m along the parent's x, from xyz


@dataclass(frozen=True)
class SimModel:
    """The simulation URDF (:attr:`urdf`), what it was built from and the track elements."""

    urdf: UrdfModel
    description: UrdfModel
    elements: tuple[Element, ...]
    chassis_cog_offset: Vec3   # m, base_link axes, applied to the S1 CoG
    solids: dict[str, tuple[str, ...]]  # solid link -> the simulation links that make it up

    def text(self) -> str:
        """The whole simulation URDF (every description link and joint + the track model)."""
        return to_urdf(self.urdf)

    def frames(self) -> dict[str, Joint]:
        """Pure frames: massless links without geometry and without children (base_footprint,
        the sensor frames), each with the joint that carries it. They have no physics."""
        parents = {j.parent for j in self.urdf.joints}
        out = {}
        for lk in self.urdf.links:
            massless = lk.inertial is None or lk.inertial.mass == 0.0
            if massless and not lk.visuals and not lk.collisions and lk.name not in parents:
                out[lk.name] = next(j for j in self.urdf.joints if j.child == lk.name)
        return out

    def physics_urdf(self) -> UrdfModel:
        """What pybullet loads: :attr:`urdf` without the pure :meth:`frames`. Massless links
        change nothing physically but cost pybullet ~12 % of its step time (measured: six
        frames, one of them revolute); the simulator resolves their poses from the model."""
        frames = self.frames()
        return replace(self.urdf, links=tuple(lk for lk in self.urdf.links if lk.name not in frames),
                       joints=tuple(j for j in self.urdf.joints if j.child not in frames))

    def physics_text(self) -> str:
        return to_urdf(self.physics_urdf())


# ------------------------------------------------------------ description
def description_for(robot: Robot) -> UrdfModel:
    """The description URDF that belongs to ``robot``.

    ``b2p2_description/urdf/b2p2.urdf`` next to the YAML the robot was loaded from (the
    installed share directory or the source tree: ``<pkg>/config/b2p2.yaml`` ->
    ``<pkg>/urdf/b2p2.urdf``). A robot from another YAML (tests, variants) has no
    committed URDF: its URDF is generated by the same generator that writes the committed
    file (:func:`b2p2_core.description.urdf`).
    """
    src = Path(robot.source) if robot.source and not robot.source.startswith("<") else None
    if src is not None and src.parent.name == "config":
        cand = src.parent.parent / "urdf" / "b2p2.urdf"
        if cand.is_file():
            return load_urdf(cand)

    return parse_urdf(generate(robot))


def _cylinder(link: Link, name: str) -> Geometry:
    for g in link.collisions:
        if g.name == name and g.kind == "cylinder":
            return g
    raise ValueError(f"description URDF: link {link.name!r} has no collision cylinder {name!r}")


def _box(link: Link, name: str) -> Geometry:
    for g in link.visuals:
        if g.name == name and g.kind == "box":
            return g
    raise ValueError(f"description URDF: link {link.name!r} has no visual box {name!r}")


def _without(gs: tuple[Geometry, ...], names: set[str]) -> tuple[Geometry, ...]:
    return tuple(g for g in gs if g.name not in names)


def _box_inertia(m: float, sx: float, sy: float, sz: float) -> tuple[float, ...]:
    return (m * (sy * sy + sz * sz) / 12, 0.0, 0.0, m * (sx * sx + sz * sz) / 12, 0.0, m * (sx * sx + sy * sy) / 12)


def _pulley_inertia(m: float, r: float, w: float) -> tuple[float, ...]:
    i_ax, i_t = 0.5 * m * r * r, m * (3 * r * r + w * w) / 12  # solid disc, axis y
    return (i_t, 0.0, 0.0, i_ax, 0.0, i_t)


# ------------------------------------------------------------------ model
def sim_model(robot: Robot, params: SimParams, description: UrdfModel | None = None) -> SimModel:
    """Build the simulation model from the description URDF (see the module docstring)."""
    d = description or description_for(robot)
    params = params.for_robot(robot)
    m_e = params.element_mass
    off = params.mass_model.offset(robot)
    base, front, ext = (d.link(n) for n in SOLIDS)
    fj, ej = d.joint(robot.front.name), d.joint(robot.elongation.name)
    if (fj.parent, fj.child, ej.parent, ej.child) != ("base_link", "front_link", "front_link", "extension_link"):
        raise ValueError("description URDF: front_joint must join base_link -> front_link, "
                         "elongation_joint front_link -> extension_link")
    l1 = fj.xyz[0]
    els: list[Element] = []
    moved: dict[str, set[str]] = {n: set() for n in SOLIDS}
    new_links: dict[str, Link] = {}
    new_joints: dict[str, Joint] = {}
    belly_joints: dict[str, Joint] = {}  # carrier link -> its joint on base_link (slack belly only)
    drive: dict[str, Link] = {}
    vmax = robot.max_track_speed
    for side, tj_name in (("left", robot.left_track_joint), ("right", robot.right_track_joint)):
        tj = d.joint(tj_name)
        if tj.parent != "base_link" or tj.type != "continuous" or any(tj.rpy):
            raise ValueError(f"description URDF: {tj_name} must be a continuous joint on base_link")
        sprocket = d.link(tj.child)
        if sprocket.inertial is None or sprocket.inertial.mass > m_e:
            raise ValueError(f"element_mass {m_e} kg is below the drive pulley's mass")
        p2, p3 = _cylinder(base, f"{side}_pulley_2"), _cylinder(ext, f"{side}_pulley_3")
        moved["base_link"].add(p2.name)
        moved["extension_link"].add(p3.name)
        rad, tw = p2.radius, p2.length
        y = tj.xyz[1]
        l2 = p3.xyz[0]
        # Drive pulley: the description's link, topped up to element_mass from base_link.
        drive[tj.child] = replace(sprocket, inertial=InertialSpec(m_e, sprocket.inertial.cog, _pulley_inertia(m_e, rad, tw)))  # type: ignore[arg-type]
        mine: dict[str, Element] = {"pulley_1": Element(tj_name, tj.child, "base_link", "pulley", side, tj.xyz,
                                                         m_e - sprocket.inertial.mass)}
        pulley_limit = Limit(None, None, params.track_force_limit * rad, vmax / rad)
        for parent, g, n in (("base_link", p2, 2), ("extension_link", p3, 3)):
            link = f"{side}_pulley_{n}_link"
            geom = replace(g, xyz=(0.0, 0.0, 0.0))
            vis = replace(geom, material=next((v.material for v in d.link(parent).visuals if v.name == g.name), "rubber"))
            new_links[link] = Link(link, InertialSpec(m_e, (0.0, 0.0, 0.0), _pulley_inertia(m_e, rad, tw)),  # type: ignore[arg-type]
                                   (vis,), (geom,))
            new_joints[link] = Joint(f"{side}_pulley_{n}_joint", "continuous", parent, link, g.xyz, (0.0, 0.0, 0.0),
                                     (0.0, 1.0, 0.0), pulley_limit)
            mine[f"pulley_{n}"] = Element(f"{side}_pulley_{n}_joint", link, parent, "pulley", side, g.xyz, m_e)
        for parent, name, length in (("base_link", "chassis", l1), ("front_link", "front", l2),
                                     ("extension_link", "extension", l2)):
            link = f"{side}_belt_{name}_link"
            size = (length, tw, 2 * rad)
            box = Geometry(f"{side}_belt_{name}", "box", (length / 2, 0.0, 0.0), size=size, material="rubber")
            new_links[link] = Link(link, InertialSpec(m_e, (length / 2, 0.0, 0.0), _box_inertia(m_e, *size)),  # type: ignore[arg-type]
                                   (box,), (replace(box, material=""),))
            on, at = parent, (0.0, y, 0.0)
            if name == "chassis" and params.belly_max_depth > 0:
                # the slack belly: the chassis slab rides on a carrier that gives upwards
                on, at = f"{side}_belly_link", (0.0, 0.0, 0.0)
                new_links[on] = Link(on, InertialSpec(BELLY_CARRIER_MASS, (length / 2, 0.0, 0.0),  # type: ignore[arg-type]
                                                      _box_inertia(BELLY_CARRIER_MASS, *size)), (), ())
                belly_joints[on] = Joint(f"{side}_belly_joint", "prismatic", parent, on, (0.0, y, 0.0), (0.0, 0.0, 0.0),
                                         (0.0, 0.0, 1.0), Limit(0.0, params.belly_max_depth, params.belly_force, 1.0))
            # Travel far beyond need: the simulator re-centres the slab after every step.
            new_joints[link] = Joint(f"{side}_belt_{name}_joint", "prismatic", on, link, at, (0.0, 0.0, 0.0),
                                     (1.0, 0.0, 0.0), Limit(-1000.0, 1000.0, params.track_force_limit, vmax))
            mine[name] = Element(f"{side}_belt_{name}_joint", link, parent, "slab", side, (0.0, y, 0.0), m_e, length)
        # The order the model always had (pybullet link order): pulley 1, 2, slabs, pulley 3.
        els += [mine[k] for k in ("pulley_1", "pulley_2", "chassis", "front", "extension", "pulley_3")]
    # Solids: the description links with mass, each with the elements it carries.
    solids = {"base_link": ("base_link", *drive), "front_link": ("front_link",), "extension_link": ("extension_link",)}
    links: dict[str, Link] = {}
    scale = 1.0 - 2.0 * (params.body_clearance + params.belly_max_depth) / _box(base, "chassis_body").size[2]
    for name in SOLIDS:
        lk = d.link(name)
        assert lk.inertial is not None
        members = [lk] + [d.link(n) for n in solids[name][1:]]
        mass, mom = 0.0, [0.0, 0.0, 0.0]
        for mlk in members:
            at = (0.0, 0.0, 0.0) if mlk is lk else next(j.xyz for j in d.joints if j.child == mlk.name)
            assert mlk.inertial is not None
            mass += mlk.inertial.mass
            for i in range(3):
                mom[i] += mlk.inertial.mass * (at[i] + mlk.inertial.cog[i])
        if name == "base_link":
            mom = [mo + mass * o for mo, o in zip(mom, off)]
        carried = [e for e in els if e.parent == name]
        m_rest = mass - m_e * len(carried)  # drive pulleys (members) weigh m_e in the simulation too
        if name == "base_link":
            for bj in belly_joints.values():
                m_rest -= BELLY_CARRIER_MASS
                for i, c in enumerate((l1 / 2, bj.xyz[1], bj.xyz[2])):
                    mom[i] -= BELLY_CARRIER_MASS * c
        if m_rest <= 0:
            raise ValueError("element_mass too large for the solids")
        for e in carried:
            ex = e.xyz[0] + e.length / 2
            for i, c in enumerate((ex, e.xyz[1], e.xyz[2])):
                mom[i] -= m_e * c
        rest = InertialSpec(m_rest, tuple(mo / m_rest for mo in mom), lk.inertial.inertia)  # type: ignore[arg-type]
        collisions = _without(lk.collisions, moved[name])
        if name in ("base_link", "front_link"):
            body = _box(lk, "chassis_body" if name == "base_link" else "front_body")
            collisions += (replace(body, size=(body.size[0], body.size[1], body.size[2] * scale), material=""),)
        links[name] = replace(lk, inertial=rest, visuals=_without(lk.visuals, moved[name]), collisions=collisions)
        solids[name] = solids[name] + tuple(e.link for e in carried if e.link not in solids[name])
        if name == "base_link":
            solids[name] = solids[name] + tuple(belly_joints)
    links.update(drive)
    # Link / joint order: the solids, the elements (as the model always had them), then the
    # description's other links and joints (base_footprint, sensor frames) as in its file.
    el_links = [e.link for e in els]
    out_links = [links[n] for n in SOLIDS] + [links.get(n) or new_links[n] for n in el_links]
    out_links += [new_links[n] for n in belly_joints]
    out_links += [lk for lk in d.links if lk.name not in links and lk.name not in new_links]
    by_child = {j.child: j for j in d.joints}
    out_joints = [fj, ej] + [by_child.get(n) or new_joints[n] for n in el_links] + list(belly_joints.values())
    out_joints += [j for j in d.joints if j not in out_joints]
    sim = UrdfModel(d.name, tuple(out_links), tuple(out_joints), dict(d.materials),
                    comment=(f"Generated by b2p2_core.sim.model from the description URDF ({d.name}) + the track model "
                             f"of physics.yaml; mass model {params.mass_model.name!r}, chassis CoG offset {off}."))
    return SimModel(sim, d, tuple(els), off, solids)


def elements(robot: Robot, params: SimParams | None = None) -> list[Element]:
    """The 12 driven belt elements (6 per side) in URDF order."""
    return list(sim_model(robot, params or SimParams()).elements)


def sim_urdf(robot: Robot, params: SimParams) -> str:
    """URDF text of the simulation model (see the module docstring)."""
    return sim_model(robot, params).text()


def write_sim_urdf(model: SimModel, directory: str | os.PathLike[str] | None = None) -> Path:
    """Write the URDF pybullet loads (:meth:`SimModel.physics_text`) into a cache directory
    (content-addressed name), return its path."""
    text = model.physics_text()
    d = Path(directory) if directory else Path(os.environ.get("B2P2_SIM_CACHE", Path(tempfile.gettempdir()) / "b2p2_sim_cache"))
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"b2p2_sim_{hashlib.sha1(text.encode()).hexdigest()[:12]}.urdf"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    return path


__all__ = ["Element", "SimModel", "SIDES", "SOLIDS", "description_for", "elements", "sim_model", "sim_urdf",
           "write_sim_urdf"]
