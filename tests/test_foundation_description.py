"""The URDF agrees with the robot YAML, loads in pybullet and weighs what the thesis says."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from b2p2_core.description import urdf
from b2p2_core.robot import load_robot
from b2p2_core.tension import axle_positions, hull_perimeter, tensioned_elongation, tensioned_theta_limit

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "b2p2_description" / "urdf" / "b2p2.urdf"


def test_committed_urdf_is_generated_from_the_yaml():
    assert URDF.read_text(encoding="utf-8") == urdf(), (
        "b2p2.urdf is stale: run `python -m b2p2_core.description b2p2_description/urdf/b2p2.urdf`")


def test_yaml_values_are_consistent():
    r = load_robot()
    assert math.isclose(r.total_mass, 8.315283, abs_tol=1e-6)
    assert math.isclose(r.wheel_circumference, 2 * math.pi * 0.06)
    # K was chosen so that the tensioned law gives l = 0.10 m at θ = 0 (YAML comment).
    assert math.isclose(float(tensioned_elongation(r, 0.0)), 0.10, abs_tol=1e-12)
    assert math.isclose(float(hull_perimeter(r, 0.0, 0.10)), r.track_nominal_length, abs_tol=1e-12)
    # The θ limits lie inside the range over which f keeps l within the lead-screw travel.
    assert r.front.upper <= tensioned_theta_limit(r) and -r.front.lower <= tensioned_theta_limit(r)


def _joints(root: ET.Element) -> dict[str, ET.Element]:
    return {j.get("name"): j for j in root.iter("joint")}


def test_urdf_joints_follow_the_yaml():
    r = load_robot()
    joints = _joints(ET.parse(URDF).getroot())
    expect = {r.front.name: ("revolute", r.front), r.elongation.name: ("prismatic", r.elongation)}
    for name, (kind, lim) in expect.items():
        j = joints[name]
        assert j.get("type") == kind
        limit = j.find("limit")
        assert limit is not None
        for attr in ("lower", "upper", "velocity", "effort"):
            assert float(limit.get(attr)) == pytest.approx(getattr(lim, attr)), (name, attr)
    for name in (r.left_track_joint, r.right_track_joint):
        assert joints[name].get("type") == "continuous"
    # θ > 0 lifts the front part: the hinge turns about -y (REP 103: +y pitches the nose down).
    assert joints[r.front.name].find("axis").get("xyz") == "0 -1 0"
    assert joints[r.front.name].find("origin").get("xyz").split()[0] == f"{r.axle_1_2:.9g}"


def test_urdf_loads_in_pybullet_with_the_thesis_mass():
    pybullet = pytest.importorskip("pybullet")
    r = load_robot()
    cid = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(URDF), [0, 0, r.pulley_radius], physicsClientId=cid)
        n = pybullet.getNumJoints(body, physicsClientId=cid)
        mass = pybullet.getDynamicsInfo(body, -1, physicsClientId=cid)[0]
        info = {}
        for j in range(n):
            mass += pybullet.getDynamicsInfo(body, j, physicsClientId=cid)[0]
            ji = pybullet.getJointInfo(body, j, physicsClientId=cid)
            info[ji[1].decode()] = ji
        assert mass == pytest.approx(8.315, abs=0.01)
        front, elong = info[r.front.name], info[r.elongation.name]
        assert front[2] == pybullet.JOINT_REVOLUTE and elong[2] == pybullet.JOINT_PRISMATIC
        assert (front[8], front[9]) == pytest.approx((r.front.lower, r.front.upper))
        assert (elong[8], elong[9]) == pytest.approx((r.elongation.lower, r.elongation.upper))
        assert (front[10], front[11]) == pytest.approx((r.front.effort, r.front.velocity))
        # Lifting the front part raises axle 3 where b2p2_core.tension puts it.
        theta, l = 0.5, 0.12
        pybullet.resetJointState(body, front[0], theta, physicsClientId=cid)
        pybullet.resetJointState(body, elong[0], l, physicsClientId=cid)
        ext = pybullet.getLinkState(body, elong[0], computeForwardKinematics=True, physicsClientId=cid)
        rot = pybullet.getMatrixFromQuaternion(ext[5])
        axle3 = [ext[4][k] + rot[3 * k] * r.axle_2_3_min for k in range(3)]  # + R (L2, 0, 0)
        expect_xz = axle_positions(r, theta, l)[2]
        assert axle3[0] == pytest.approx(expect_xz[0], abs=1e-6)
        assert axle3[2] - r.pulley_radius == pytest.approx(expect_xz[1], abs=1e-6)
        assert expect_xz[1] > 0.1, "θ = +0.5 rad must lift the front part"
    finally:
        pybullet.disconnect(cid)
