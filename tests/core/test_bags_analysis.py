"""Climb analysis on synthetic bags with known mass transfers (Table 3.1 / Fig. 3.12 / 3.19)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from b2p2_core.bag.analysis import AnalysisConfig, analyze, derivatives, write_report
from b2p2_core.bag.plots import write_plots
from b2p2_core.bag.synthetic import ClimbSpec, Transfer, write_climb_bag
from b2p2_core.robot import load_robot


@pytest.fixture(scope="module")
def climb(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "climb"
    expected = write_climb_bag(path)
    return path, expected, analyze(path)


def test_mass_transfers_have_the_known_figures(climb):
    _path, expected, report = climb
    mts = report["mass_transfers"]
    assert len(mts) == len(expected["transfers"]) == 3
    for got, want in zip(mts, expected["transfers"]):
        assert got["start"] == pytest.approx(want["start"], abs=0.1)
        assert got["end"] == pytest.approx(want["end"], abs=0.1)
        assert got["max_rate"] == pytest.approx(want["max_rate"], rel=0.02)
        assert got["mean_rate"] == pytest.approx(want["mean_rate"], rel=0.06)
        assert got["max_inclination"] == pytest.approx(want["max_inclination"], abs=0.2)
        assert abs(got["mean_acceleration"]) < 0.05 * want["max_rate"]  # symmetric fall: mean β̈ ≈ 0
    assert report["last_step"]["max_rate"] == pytest.approx(expected["transfers"][-1]["max_rate"], rel=0.02)


def test_phases_and_steps_from_the_climber(climb):
    _path, _expected, report = climb
    names = [p["name"][:2] for p in report["phases"]]
    assert names == ["A1", "A2", "A3"]
    assert report["phases"][1]["mass_transfers"] == [0, 1] and report["phases"][2]["mass_transfers"] == [2]
    assert report["steps_climbed"] == {"value": 3, "source": "stair_climber/state",
                                       "all": {"stair_climber/state": 3, "mass transfers": 3}}
    eng = report["engagement"]
    assert eng["climber_recorded"] and eng["engaged_spans"][0]["end"] == pytest.approx(13.0)


def test_phases_from_motion_without_climber(tmp_path: Path):
    spec = ClimbSpec(duration=9.0, transfers=[Transfer(1.0, 1.0, 2.5, 1.5, 15.0), Transfer(4.5, 1.0, 6.0, 2.0, 25.0)],
                     climber_states=[])
    write_climb_bag(tmp_path / "m", spec)
    r = analyze(tmp_path / "m")
    ph = {p["name"][:2]: p for p in r["phases"]}
    assert set(ph) == {"A1", "A2", "A3"} and all(p["source"] == "inclination" for p in ph.values())
    assert ph["A1"]["end"] == pytest.approx(1.0, abs=0.35)  # β leaves its initial level
    assert ph["A3"]["start"] == pytest.approx(4.0, abs=0.1) and ph["A3"]["end"] == pytest.approx(8.0, abs=0.1)
    assert r["steps_climbed"]["value"] == 2


def test_sensor_health_gaps_and_rejected_frames(climb):
    _path, expected, report = climb
    health = report["sensor_health"]
    front = health["topics"]["/imu/front"]
    assert front["gaps"] == 1 and front["max_gap"] == pytest.approx(0.51, abs=0.02)
    assert front["largest_gaps"][0]["at"] == pytest.approx(expected["gap"][0] - 0.01, abs=0.02)
    assert health["topics"]["/imu/chassis"]["gaps"] == 0
    assert health["topics"]["/imu/chassis"]["rate_hz"] == pytest.approx(100.0, rel=0.01)
    assert health["sensor_board"]["frames_rejected"] == expected["rejected_frames"]


def test_cog_zmp_trajectories_agree_with_the_stability_model(climb):
    _path, _expected, report = climb
    cz = report["series"]["cog_zmp"]
    from b2p2_core.kinematics import q_from_planar
    from b2p2_core.stability import centre_of_gravity

    robot = load_robot()
    t = np.asarray(cz["t"])
    cog = np.asarray(cz["cog_x"])
    # at rest (t < 1 s, flat, θ = 0, l = 0.1) the CoG and the ZMP coincide
    rest = t < 0.9
    assert np.allclose(np.asarray(cz["zmp_x"], dtype=float)[rest], cog[rest], atol=1e-3)
    expected = centre_of_gravity(robot, q_from_planar(0.0, 0.0, 0.0, 0.0, 0.1))[0]
    assert cog[0] == pytest.approx(expected, abs=1e-6)
    # tilted nose-up by 20° the CoG moves back towards axle 1
    assert cog.min() < expected - 0.01
    assert 0.0 < report["cog_zmp"]["mean_abs_gap"] < 0.02


def test_zmp_matches_stability_zmp_pointwise():
    """The vectorised planar ZMP of the analysis equals b2p2_core.stability.zmp."""
    from b2p2_core.bag.analysis import Series, cog_zmp
    from b2p2_core.stability import zmp

    robot = load_robot()
    hz = 50.0
    t = np.arange(0, 4, 1 / hz)
    beta = 0.3 * np.sin(1.3 * t)
    theta = 0.4 * np.sin(0.7 * t)
    s = Series(start_ns=0, beta_t=list(t), beta=list(beta), js_t=list(t),
               js=[(th, 0.1, 2.0, 2.0) for th in theta])
    cfg = AnalysisConfig(cog_hz=hz, smooth_window=0.2)
    out = cog_zmp(s, robot, cfg)
    k = 100
    v = 2.0 * robot.pulley_radius
    x = np.concatenate([[0], np.cumsum(v * np.cos(beta[:-1]) / hz)])
    z = np.concatenate([[0], np.cumsum(v * np.sin(beta[:-1]) / hz)])
    q = np.stack([x, 0 * t, z, 0 * t, 0 * t, beta, theta, 0.1 + 0 * t], axis=1)
    qd = np.stack([derivatives(q[:, j], hz, 0.2)[1] for j in range(8)], axis=1)
    qdd = np.stack([derivatives(q[:, j], hz, 0.2)[2] for j in range(8)], axis=1)
    ref = zmp(robot, q[k], qd[k], qdd[k], ground_height=z[k] - robot.pulley_radius)[0] - x[k]
    assert out["zmp_x"][k] == pytest.approx(ref, abs=2e-3)


def test_tension_violations_from_joint_states(tmp_path: Path):
    """A posture outside the perimeter band is reported as a violation span."""
    from b2p2_core.bag.analysis import Series, _tension_section

    robot = load_robot()
    t = list(np.arange(0.0, 2.0, 0.02))
    js = [(0.0, 0.1 if not (0.5 <= x < 1.0) else 0.2, 0.0, 0.0) for x in t]  # l = 0.2 at θ = 0: over-stretched
    out = _tension_section(Series(js_t=t, js=js), robot)["from_joint_states"]
    assert out["violations"] == 1 and out["over_stretched"][0]["start"] == pytest.approx(0.5, abs=0.03)
    assert out["derailed"] == [] and out["worst_excess"] > 0.05


def test_report_json_and_plots(climb, tmp_path: Path):
    _path, _expected, report = climb
    p = write_report(report, tmp_path / "report.json")
    data = json.loads(p.read_text())
    assert "series" not in data and len(data["mass_transfers"]) == 3
    made = write_plots(report, tmp_path)
    assert [m.name for m in made] == ["inclination.png", "cog_zmp.png"]
    assert all(m.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and m.stat().st_size > 10_000 for m in made)


def test_derivatives_of_a_known_signal():
    hz = 100.0
    t = np.arange(0, 3, 1 / hz)
    y = np.sin(2 * t)
    s, d1, d2 = derivatives(y, hz, 0.15)
    inner = slice(20, -20)
    assert np.allclose(d1[inner], 2 * np.cos(2 * t[inner]), atol=1e-3)
    assert np.allclose(d2[inner], -4 * np.sin(2 * t[inner]), atol=2e-2)
    assert math.isclose(float(s[150]), float(y[150]), abs_tol=1e-4)


def test_planar_solid_cogs_equal_the_dh_model():
    from b2p2_core.bag.analysis import planar_solid_cogs
    from b2p2_core.kinematics import q_from_planar, solid_cogs

    robot = load_robot()
    rng = np.random.default_rng(3)
    x, z, b = rng.normal(size=30), rng.normal(size=30), rng.uniform(-1.2, 1.2, 30)
    th, el = rng.uniform(-1.5, 1.5, 30), rng.uniform(0.0, 0.2, 30)
    fast = planar_solid_cogs(robot, x, z, b, th, el)
    ref = np.stack([solid_cogs(robot, q_from_planar(*v)) for v in zip(x, z, b, th, el)])
    assert np.allclose(fast, ref, atol=1e-12)


def test_phases_from_a_hesitating_climber():
    """INTERMEDIATE / LAST_STEP flips on the way up stay A2; A3 is the last LAST_STEP to DONE."""
    from b2p2_core.bag.analysis import Series, _phases_from_climber

    states = [(0.0, 0), (1.0, 1), (2.0, 2), (3.0, 3), (3.5, 2), (5.0, 3), (5.2, 2), (7.0, 3), (9.0, 4)]
    s = Series(climber=[(t, st, st in (1, 2, 3), 0, "", False) for t, st in states])
    ph = _phases_from_climber(s, 10.0)
    assert [(p["name"][:2], p["start"], p["end"]) for p in ph] == [("A1", 1.0, 2.0), ("A2", 2.0, 7.0),
                                                                   ("A3", 7.0, 9.0)]


def test_garbage_messages_are_counted_not_fatal(tmp_path: Path):
    from b2p2_core.bag import qos
    from b2p2_core.bag.writer import BagWriter, TopicSpec

    w = BagWriter(tmp_path / "bad")
    w.add_topic(TopicSpec("/imu/chassis", "sensor_msgs/msg/Imu", [qos.make_profile()]))
    w.add_topic(TopicSpec("/stair_climber/state", "b2p2_msgs/msg/ClimberState", [qos.make_profile()]))
    for k in range(50):
        w.write("/imu/chassis", b"\x00\x01\x00\x00garbage", 10**9 + k * 10**7)
        w.write("/stair_climber/state", b"\x00\x01\x00\x00\xff", 10**9 + k * 10**7 + 1)
    w.close()
    r = analyze(tmp_path / "bad")
    assert r["sensor_health"]["decode_errors"] == {"/imu/chassis": 50, "/stair_climber/state": 50}
    assert r["mass_transfers"] == [] and r["sensor_health"]["topics"]["/imu/chassis"]["count"] == 50


@pytest.mark.parametrize("ns", ["", "/b2p2"])
def test_robot_joint_states_not_mixed_with_the_sensor_board_servo(tmp_path: Path, ns: str):
    """A bringup with --all records <ns>/joint_states and <ns>/sensor_board/joint_states (the IR
    support servo): only the robot's is analysed, each topic has its own decode throttle."""
    from rosbags.typesys import Stores, get_typestore

    from b2p2_core.bag import qos
    from b2p2_core.bag.analysis import collect, robot_joint_states_topic
    from b2p2_core.bag.reader import BagReader
    from b2p2_core.bag.writer import BagWriter, TopicSpec

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    JS, Header, Time = T["sensor_msgs/msg/JointState"], T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    w = BagWriter(tmp_path / "both")
    for topic in (f"{ns}/sensor_board/joint_states", f"{ns}/joint_states"):
        w.add_topic(TopicSpec(topic, "sensor_msgs/msg/JointState", [qos.make_profile()]))
    t0 = 10**9
    n = 100
    for k in range(n):  # 100 Hz each; the servo's message 1 µs before the robot's
        t = t0 + k * 10_000_000
        servo = JS(Header(Time(t // 10**9, t % 10**9), ""), ["ir_support_joint"], np.array([0.3]), np.zeros(0),
                   np.zeros(0))
        robot = JS(Header(Time(t // 10**9, t % 10**9), ""), ["left_track_joint", "right_track_joint", "front_joint",
                                                             "elongation_joint"],
                   np.array([0.0, 0.0, 0.5, 0.12]), np.array([1.0, 1.0, 0.0, 0.0]), np.zeros(0))
        w.write(f"{ns}/sensor_board/joint_states", bytes(ts.serialize_cdr(servo, "sensor_msgs/msg/JointState")), t - 1000)
        w.write(f"{ns}/joint_states", bytes(ts.serialize_cdr(robot, "sensor_msgs/msg/JointState")), t)
    w.close()
    reader = BagReader(tmp_path / "both")
    assert robot_joint_states_topic(reader.topics, None) == f"{ns}/joint_states"
    s = collect(reader)
    assert len(s.js) == n  # every robot message, none of the servo's (a shared throttle kept the servo's)
    assert all(row == (0.5, 0.12, 1.0, 1.0) for row in s.js)
    # without the robot's topic, a servo-only JointState topic adds no NaN rows either
    s2 = collect(BagReader(tmp_path / "both"), AnalysisConfig(joint_states_topic=f"{ns}/sensor_board/joint_states"))
    assert s2.js == []


def test_robot_joint_states_topic_follows_the_imu_namespace():
    from types import SimpleNamespace

    from b2p2_core.bag.analysis import robot_joint_states_topic

    js = SimpleNamespace(type="sensor_msgs/msg/JointState")
    topics = {"/joint_states": js, "/r2/joint_states": js, "/r2/sensor_board/joint_states": js,
              "/r2/imu/chassis": SimpleNamespace(type="sensor_msgs/msg/Imu"), "/my_joint_states": js}
    assert robot_joint_states_topic(topics, "/r2/imu/chassis") == "/r2/joint_states"
    assert robot_joint_states_topic(topics, None) == "/joint_states"
    assert robot_joint_states_topic({"/sensor_board/joint_states": js}, None) == "/sensor_board/joint_states"
    assert robot_joint_states_topic({"/my_joint_states": js}, None) is None
