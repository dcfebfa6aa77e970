"""The simulation model is b2p2_description's URDF plus the track model (no ROS).

Every link and joint of the description URDF is in the simulation model with the same
type, origin, axis, limits, inertia and geometry; each solid (S1 = base_link + drive
pulleys, S2 = front_link, S3 = extension_link, with the belt elements they carry) keeps the
description's mass and CoG, the chassis CoG moved by exactly the robot YAML's calibration
under the ``calibrated`` mass model and not at all under ``thesis``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from b2p2_core.robot import load_robot, robot_from_mapping
from b2p2_core.sim.model import SOLIDS, SimModel, description_for, sim_model
from b2p2_core.sim.params import load_sim_params, sim_params_from_mapping
from b2p2_core.sim.urdf import Joint, UrdfModel, description_urdf_path, load_urdf, parse_urdf, to_urdf

ROOT = Path(__file__).resolve().parents[2]
COMMITTED_URDF = ROOT / "b2p2_description" / "urdf" / "b2p2.urdf"
URDF_TOTAL_MASS = 8.315283  # kg, the description URDF (= Appendix B.3)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def description() -> UrdfModel:
    return load_urdf(COMMITTED_URDF)


def _models(robot) -> dict[str, SimModel]:
    return {m: sim_model(robot, load_sim_params(mass_model=m)) for m in ("thesis", "calibrated")}


def _joint_key(j: Joint) -> tuple:
    return (j.type, j.parent, j.child, j.xyz, j.rpy, j.axis if j.type != "fixed" else None, j.limit)


def test_the_simulator_reads_the_description_urdf(robot, description) -> None:
    # Found like the robot YAML (installed share dir, else the source tree), same content.
    assert description_urdf_path().read_text(encoding="utf-8") == COMMITTED_URDF.read_text(encoding="utf-8")
    assert description_for(robot) == description
    assert description.total_mass() == pytest.approx(URDF_TOTAL_MASS, abs=1e-9)
    # The writer round-trips what the parser read.
    assert parse_urdf(to_urdf(description)) == description


@pytest.mark.parametrize("mass_model", ["thesis", "calibrated"])
def test_every_description_link_and_joint_is_in_the_model_unchanged(robot, description, mass_model) -> None:
    model = sim_model(robot, load_sim_params(mass_model=mass_model))
    sim = model.urdf
    sim_links = {lk.name: lk for lk in sim.links}
    sim_joints = {j.name: j for j in sim.joints}
    for j in description.joints:
        assert j.name in sim_joints, j.name
        assert _joint_key(sim_joints[j.name]) == _joint_key(j), j.name
    drive = {description.joint(n).child for n in (robot.left_track_joint, robot.right_track_joint)}
    m_e = load_sim_params().element_mass
    for lk in description.links:
        assert lk.name in sim_links, lk.name
        got = sim_links[lk.name].inertial
        assert got is not None and lk.inertial is not None
        if lk.name in drive:  # the drive pulley: the same disc, weighing element_mass
            assert got.mass == pytest.approx(m_e)
            assert np.allclose(got.inertia, np.array(lk.inertial.inertia) * m_e / lk.inertial.mass, rtol=1e-6, atol=0)
            assert got.cog == lk.inertial.cog
        elif lk.name in SOLIDS:
            assert got.inertia == lk.inertial.inertia, lk.name
        else:  # base_footprint and the sensor frames: massless pure frames
            assert got == lk.inertial and lk.inertial.mass == 0.0
    # The track model adds 2 x 5 links (pulleys 2, 3 and the three slabs per side) and, for a
    # slack belly, the carrier each chassis slab rides on; nothing else.
    bellies = 2 if robot.belly_hug_depth > 0 else 0
    assert len(sim.links) == len(description.links) + 10 + bellies
    assert sorted(lk.name for lk in sim.links if "belly" in lk.name) == ["left_belly_link", "right_belly_link"][:bellies]
    assert {e.link for e in model.elements} >= drive and len(model.elements) == 12


def _placed(model: UrdfModel, kind: str) -> list[tuple]:
    """Every visual / collision as (kind, shape, size, pose in its solid's frame)."""
    at = {j.child: (j.parent, np.array(j.xyz)) for j in model.joints if j.type in ("continuous", "fixed")}
    out = []
    for lk in model.links:
        parent, off = at.get(lk.name, (lk.name, np.zeros(3)))
        for g in getattr(lk, kind):
            out.append((parent, g.kind, g.size, g.radius, g.length, tuple(np.round(off + g.xyz, 9)), g.rpy))
    return out


def test_description_geometry_is_kept_and_only_the_documented_collisions_are_added(robot, description) -> None:
    sim = sim_model(robot, load_sim_params()).urdf
    vis, col = _placed(sim, "visuals"), _placed(sim, "collisions")
    for g in _placed(description, "visuals"):
        assert g in vis, g
    for g in _placed(description, "collisions"):
        assert g in col, g  # the pulleys' cylinders, where the description has them
    added = [g for g in col if g not in _placed(description, "collisions")]
    slabs = [g for g in added if "_belt_" in g[0]]
    bodies = [g for g in added if g not in slabs]
    assert len(slabs) == 6
    # Chassis and front-part bodies: the description's visual boxes, lower by the clearance
    # above the belly's deepest hug.
    assert sorted(b[0] for b in bodies) == ["base_link", "front_link"]
    clearance = load_sim_params().body_clearance + robot.belly_hug_depth
    chassis = next(b for b in bodies if b[0] == "base_link")
    assert chassis[2][2] == pytest.approx(robot.body_height - 2 * clearance)


@pytest.mark.parametrize("mass_model", ["thesis", "calibrated"])
def test_solids_keep_the_description_masses_and_cogs_but_the_calibration(robot, description, mass_model) -> None:
    model = sim_model(robot, load_sim_params(mass_model=mass_model))
    expected_offset = np.array(robot.chassis_cog_calibration if mass_model == "calibrated" else (0.0, 0.0, 0.0))
    assert np.array_equal(model.chassis_cog_offset, expected_offset)
    if mass_model == "calibrated":
        assert np.linalg.norm(expected_offset) > 0.05  # the YAML's calibration is really applied

    def group(u: UrdfModel, links: tuple[str, ...], solid: str) -> tuple[float, np.ndarray]:
        by_child = {j.child: j for j in u.joints}

        def at(n: str) -> np.ndarray:  # the link's frame in the solid's (every joint at 0, no rotation)
            out = np.zeros(3)
            while n != solid:
                j = by_child[n]
                out, n = out + np.array(j.xyz), j.parent
            return out

        m, mom = 0.0, np.zeros(3)
        for n in links:
            i = u.link(n).inertial
            assert i is not None
            m += i.mass
            mom += i.mass * (at(n) + np.array(i.cog))
        return m, mom / m

    drive = tuple(description.joint(n).child for n in (robot.left_track_joint, robot.right_track_joint))
    described = {"base_link": ("base_link", *drive), "front_link": ("front_link",), "extension_link": ("extension_link",)}
    for solid in SOLIDS:
        m_sim, c_sim = group(model.urdf, model.solids[solid], solid)
        m_urdf, c_urdf = group(description, described[solid], solid)
        assert m_sim == pytest.approx(m_urdf, rel=1e-12), solid
        shift = expected_offset if solid == "base_link" else np.zeros(3)
        assert np.allclose(c_sim - c_urdf, shift, atol=1e-9, rtol=0), (solid, c_sim - c_urdf)
    assert model.urdf.total_mass() == pytest.approx(URDF_TOTAL_MASS, abs=1e-9)
    # solids, drive pulleys, the 10 other elements, the belly carriers
    assert sum(len(v) for v in model.solids.values()) == 3 + 2 + 10 + (2 if robot.belly_hug_depth > 0 else 0)


def test_pybullet_loads_the_model_with_the_description_mass(robot) -> None:
    pytest.importorskip("pybullet")
    from b2p2_core.sim.engine import Simulation

    with Simulation() as sim:
        assert sim.gt.total_mass == pytest.approx(URDF_TOTAL_MASS, abs=1e-6)
        frames = sim.model.frames()
        assert set(frames) == {"base_footprint", "chassis_imu_link", "front_imu_link", "ir_support_link",
                               "ir_lateral_left_link", "ir_lateral_right_link"}
        loaded = set(sim.link_index)
        assert loaded | set(frames) == {lk.name for lk in sim.model.urdf.links}
        # Pure frames are posed through their joint: base_footprint r below axle 1, the IMU on the chassis.
        base, _ = sim.link_pose("base_link")
        assert np.allclose(sim.link_pose("base_footprint")[0], base + [0, 0, -robot.pulley_radius], atol=1e-6)
        imu = robot.sensors["chassis_inclinometer"]
        assert imu["frame"] == "chassis_imu_link"
        assert np.allclose(sim.link_pose("chassis_imu_link")[0], base + np.array(imu["xyz"]), atol=1e-5)
        lat = robot.sensors["lateral_left"]  # looks along +y of base_link (rpy yaw +90 deg)
        pos, orn = sim.link_pose(lat["frame"])
        x_axis = np.array(sim.client.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)[:, 0]
        assert np.allclose(pos, base + np.array(lat["xyz"]), atol=1e-5) and np.allclose(x_axis, [0, 1, 0], atol=1e-5)
        with pytest.raises(KeyError):
            sim.link_pose("no_such_link")


def test_mass_model_offset_comes_from_the_robot_yaml_or_an_explicit_vector(robot) -> None:
    shipped = load_sim_params()
    assert shipped.mass_model.name == "calibrated" and shipped.mass_model.from_robot
    assert shipped.mass_model.offset(robot) == robot.chassis_cog_calibration
    assert load_sim_params(mass_model="thesis").mass_model.offset(robot) == (0.0, 0.0, 0.0)
    # One home: another calibration in the robot YAML is what "calibrated" applies.
    other = dataclasses.replace(robot, chassis_cog_calibration=(0.05, 0.0, -0.01))
    assert shipped.mass_model.offset(other) == (0.05, 0.0, -0.01)
    assert sim_model(other, shipped).chassis_cog_offset == (0.05, 0.0, -0.01)
    # A user's explicit vector still works (and ignores the robot's).
    p = sim_params_from_mapping({"mass_model": "mine", "mass_models": {"mine": {"chassis_cog_offset": [0.02, 0.0, -0.01]}}})
    assert not p.mass_model.from_robot and p.mass_model.offset(robot) == (0.02, 0.0, -0.01)
    for bad, match in (("robots", "'robot' or"), ([0.1, 0.0], "3 finite"), ([0.1, 0.0, float("nan")], "3 finite")):
        with pytest.raises(ValueError, match=match):
            sim_params_from_mapping({"mass_models": {"x": {"chassis_cog_offset": bad}}})
    with pytest.raises(ValueError, match="unknown keys"):
        sim_params_from_mapping({"mass_models": {"x": {"chassis_cog_ofset": "robot"}}})


def test_a_robot_from_another_yaml_gets_its_generated_description(robot, description) -> None:
    import yaml

    with open(robot.source, encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    same = robot_from_mapping(data)  # source "<mapping>": no committed URDF belongs to it
    assert description_for(same) == description  # same YAML data: the same URDF, generated
    data["masses"]["front"] = 1.0
    heavier = robot_from_mapping(data)
    model = sim_model(heavier, load_sim_params())
    assert model.description.link("front_link").inertial.mass == pytest.approx(1.0)  # type: ignore[union-attr]
    assert model.urdf.total_mass() == pytest.approx(URDF_TOTAL_MASS - robot.front_solid.mass + 1.0, abs=1e-9)
