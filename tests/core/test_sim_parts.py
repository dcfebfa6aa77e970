"""Simulator parts (no ROS): tension monitor and derailment, sensors, serial devices, YAML."""

from __future__ import annotations

import math
import os

import pytest

pytest.importorskip("pybullet")
serial = pytest.importorskip("serial")

from b2p2_core.protocols import motor_board as mb  # noqa: E402
from b2p2_core.protocols import sensor_board as sb  # noqa: E402
from b2p2_core.robot import load_robot  # noqa: E402
from b2p2_core.sensors.board import SensorBoardConverter  # noqa: E402
from b2p2_core.sim.devices import SimDevices  # noqa: E402
from b2p2_core.sim.engine import MODE_VELOCITY, Simulation  # noqa: E402
from b2p2_core.sim.model import sim_urdf  # noqa: E402
from b2p2_core.sim.params import load_sim_params, sim_params_from_mapping  # noqa: E402
from b2p2_core.sim.sensors import SensorConfig, SimSensors  # noqa: E402
from b2p2_core.sim.tension_monitor import TensionEventKind, TensionMonitor  # noqa: E402
from b2p2_core.sim.world import load_world, world_from_mapping  # noqa: E402
from b2p2_core.tension import tensioned_elongation  # noqa: E402


def test_model_keeps_the_thesis_masses_and_the_chosen_cog() -> None:
    r = load_robot()
    for model in ("thesis", "calibrated"):
        params = load_sim_params(mass_model=model)
        with Simulation(params=params) as sim:
            gt = sim.gt
            assert gt.total_mass == pytest.approx(r.total_mass, rel=1e-6)
            # Chassis CoG in base_link, from the links' masses (chassis, its belt elements, the
            # belly carriers).
            import numpy as np

            c = sim.client
            pos, orn = sim.link_pose("base_link")
            rot = np.array(c.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)
            names = list(sim.model.solids["base_link"])
            assert set(names) >= {"base_link"} | {e.link for e in sim.elements if e.parent == "base_link"}
            m_tot, mom = 0.0, np.zeros(3)
            for n in names:
                j = sim.link_index[n]
                m = c.getDynamicsInfo(sim.body, j)[0]
                p = c.getBasePositionAndOrientation(sim.body)[0] if j == -1 else c.getLinkState(sim.body, j)[0]
                m_tot += m
                mom += m * (rot.T @ (np.array(p) - pos))
            cog = mom / m_tot
            want = np.array(r.chassis.cog) + np.array(params.mass_model.offset(r))
            assert m_tot == pytest.approx(r.chassis.mass, rel=1e-6)
            assert np.allclose(cog, want, atol=2e-3), (model, cog, want)


def test_tension_monitor_classifies_and_latches_derailment() -> None:
    r = load_robot()
    mon = TensionMonitor(r)
    assert mon.update(0.0, 0.0, float(tensioned_elongation(r, 0.0))) == []
    ev = mon.update(0.1, 0.0, 0.20)  # θ = 0, l = 0.20: perimeter 1.877 m > L_max
    assert [e.kind for e in ev] == [TensionEventKind.OVER_STRETCHED]
    assert not mon.derailed
    ev = mon.update(0.2, 0.0, 0.0)   # l = 0: 1.477 m < L_min
    assert [e.kind for e in ev] == [TensionEventKind.DERAILED] and mon.derailed
    assert ev[0].perimeter < ev[0].perimeter_min
    assert not mon.rerail()          # still slack: cannot put the belt back
    ev = mon.update(0.3, 0.0, 0.10)
    assert [e.kind for e in ev] == [TensionEventKind.RECOVERED]
    assert mon.derailed              # latched until re-railed
    assert mon.rerail() and not mon.derailed


def test_derailed_track_stops_driving() -> None:
    with Simulation(world=load_world("flat")) as sim:
        sim.command_tracks(0.3, 0.3)
        sim.step(240)
        x0 = sim.ground_truth().position[0]
        assert x0 > 0.15
        sim.command_front(elongation=0.0)  # θ = 0, l -> 0: the belt goes slack and derails
        sim.step(4 * 240)
        kinds = [e.kind for e in sim.tension.events]
        assert TensionEventKind.DERAILED in kinds and sim.tension.derailed
        a = sim.ground_truth().position[0]
        sim.step(2 * 240)
        b = sim.ground_truth().position[0]
        assert abs(b - a) < 0.02, "a derailed track must not drive"
        assert sim.belt_speed == {"left": 0.0, "right": 0.0}
        sim.command_front(elongation=float(tensioned_elongation(sim.robot, 0.0)))
        sim.step(4 * 240)
        assert sim.tension.rerail()
        sim.step(2 * 240)
        assert sim.ground_truth().position[0] - b > 0.3


def test_ir_ray_casts_see_the_riser_through_the_sharp_curve() -> None:
    world = world_from_mapping({"obstacles": [{"type": "curb", "height": 0.3, "x": 1.0}], "robot_start": {"x": 0.0}})
    with Simulation(world=world) as sim:
        sim.step(120)
        sens = SimSensors(sim, SensorConfig(noise=False))
        snap = sens.sample()
        support_x = sim.link_pose("base_link")[0][0] + sim.robot.sensors["ir_support"]["xyz"][0]
        for d in snap.front_distance:
            assert d == pytest.approx(1.0 - support_x, abs=0.01)
        assert all(math.isinf(d) for d in snap.lateral_distance)
        conv = SensorBoardConverter.from_config({})
        # The driver's own conversion recovers the distance from each in-range model's mV.
        for curve, mv, d in zip(conv.front_curves, snap.ir_front_mv, snap.front_distance):
            back = curve.voltage_to_distance(mv / 1000.0)
            if curve.min_range <= d <= curve.max_range:
                assert back == pytest.approx(d, abs=0.01)
            else:
                assert not (curve.min_range < back < curve.max_range)
        # Noise: repeated samples differ and scatter like the model's output noise.
        noisy = SimSensors(sim, SensorConfig(noise=True, ir_period=0.0, seed=3))
        vals = [noisy.sample().ir_front_mv[3] for _ in range(60)]
        assert 5 < (max(vals) - min(vals)) < 200


def test_inclinometers_follow_the_link_orientations() -> None:
    world = world_from_mapping({"obstacles": [{"type": "stair", "stair": "thesis_real"}], "robot_start": {"x": 0.25}})
    with Simulation(world=world) as sim:
        sim.command_front(theta=0.6, elongation=float(tensioned_elongation(sim.robot, 0.6)))
        sim.step(2 * 240)
        sens = SimSensors(sim, SensorConfig(noise=False))
        snap = sens.sample()
        conv = SensorBoardConverter.from_config({})
        roll, pitch, _ = conv.chassis.raw_to_angles(*snap.chassis_raw)
        gt = sim.ground_truth()
        assert pitch == pytest.approx(gt.pitch, abs=0.01)
        gamma, _ = conv.front.raw_to_gamma(snap.front_raw)
        theta = sim.joint_state().position[2]
        assert gamma == pytest.approx(theta - gt.pitch, abs=0.01)  # γ = θ + β (5.5), β = -pitch


def test_serial_devices_speak_the_drivers_protocols(tmp_path) -> None:
    with Simulation(world=load_world("flat")) as sim:
        sens = SimSensors(sim)
        dev = SimDevices(sim, sens, run_dir=tmp_path)
        try:
            manifest = (tmp_path / "devices.yaml").read_text()
            assert "sensor_board" in manifest and os.path.islink(tmp_path / "sensor_board")
            port = serial.Serial(str(tmp_path / "sensor_board"), sb.BAUD_RATE, timeout=0)
            k = mb.DEFAULT_COUNTS_PER_UNIT["left_track_joint"]
            boards = {n: serial.Serial(str(tmp_path / f"motor_{n}"), mb.BAUD_RATE, timeout=0)
                      for n in ("left_track_joint", "right_track_joint")}

            def exchange(name: str, line: bytes) -> mb.Reply:
                boards[name].write(line)
                buf = b""
                for _ in range(200):
                    sim.step(1)
                    dev.poll()
                    buf += boards[name].read(256)
                    if buf.endswith(b"\r\n"):
                        return mb.parse_reply(buf.strip())
                raise AssertionError(f"no reply to {line!r}")

            assert exchange("left_track_joint", mb.format_command("I")).fields[0] == "left_track_joint"
            for n in boards:
                assert exchange(n, mb.format_command("+EN", 1)).keyword == "EN"
                assert exchange(n, mb.format_command("+VEL", round(0.25 * k))).keyword == "VEL"
            assert sim.motors["left_track_joint"].mode == MODE_VELOCITY
            sim.step(2 * 240)
            dev.poll()
            st = mb.FullStatus.from_reply(exchange("left_track_joint", mb.format_command("+STA?")))
            assert st.velocity / k == pytest.approx(0.25, rel=0.05)
            assert sim.ground_truth().position[0] > 0.3
            dec = sb.FrameDecoder()
            frames = dec.feed(port.read(100000))
            assert frames and dec.stats.checksum_errors == 0
            # One frame per 10 ms of simulated time; IR refreshed every 40 ms (stale flag in between).
            assert sum(1 for f in frames if not f.flags & sb.FLAG_IR_STALE) >= len(frames) // 5
            assert abs(frames[-1].chassis_raw[0] - 1024) < 10  # level
        finally:
            dev.close()
        assert not (tmp_path / "sensor_board").exists()


def test_world_and_physics_yaml_errors_are_clear() -> None:
    with pytest.raises(ValueError, match="unknown obstacle type"):
        world_from_mapping({"obstacles": [{"type": "volcano"}]})
    with pytest.raises(ValueError, match="unknown world"):
        load_world("no_such_world")
    with pytest.raises(ValueError, match="unknown physics parameters"):
        sim_params_from_mapping({"tme_step": 0.01})
    with pytest.raises(ValueError, match="unknown mass model"):
        load_sim_params(mass_model="heavy")
    bump = load_world("bumper")
    assert bump.cylinders and bump.cylinders[0].radius == pytest.approx(0.15)
    mixed = load_world("mixed")
    assert len(mixed.nosings()) == 5
    assert "<robot" in sim_urdf(load_robot(), load_sim_params())


def test_ground_truth_at_rest_cog_zmp_margin() -> None:
    import numpy as np

    with Simulation(world=load_world("flat")) as sim:
        sim.step(240)
        g = sim.ground_truth()
        r = sim.robot
        # Hand-computed CoG (θ = 0, l = f(0)): each solid's CoG, the chosen offset on S1.
        l0 = sim.joint_state().position[3]
        off = sim.params.mass_model.offset(sim.robot)
        xs = [(r.chassis.mass, r.chassis.cog[0] + off[0]), (r.front_solid.mass, r.axle_1_2 + r.front_solid.cog[0]),
              (r.extension.mass, r.axle_1_2 + l0 + r.extension.cog[0])]
        x_cog = sum(m * x for m, x in xs) / sum(m for m, _ in xs)
        assert g.cog[0] - g.position[0] == pytest.approx(x_cog, abs=0.005)
        # At rest the ZMP is the CoG's projection, on the ground.
        assert g.zmp[0] == pytest.approx(g.cog[0], abs=0.005) and g.zmp[2] == pytest.approx(0.0, abs=0.002)
        # Support polygon: the tracks' footprint; margin = distance to its nearest edge.
        cts = np.array(g.contacts)
        assert len(cts) >= 4
        xmin, xmax = cts[:, 0].min(), cts[:, 0].max()
        ymin, ymax = cts[:, 1].min(), cts[:, 1].max()
        want = min(g.cog[0] - xmin, xmax - g.cog[0], g.cog[1] - ymin, ymax - g.cog[1])
        assert g.stability_margin == pytest.approx(want, abs=0.01) and g.stability_margin > 0
        assert not g.tipped_over and g.steps_climbed == 0


def test_two_simulations_in_one_process_are_independent_and_deterministic() -> None:
    a, b = Simulation(world=load_world("curb")), Simulation(world=load_world("curb"))
    try:
        for sim in (a, b):
            sim.command_front(theta=0.5, elongation=float(tensioned_elongation(sim.robot, 0.5)))
            sim.command_tracks(0.2, 0.25)
        for _ in range(4):  # interleaved: one client's steps do not disturb the other
            a.step(120)
            b.step(120)
        ga, gb = a.ground_truth(), b.ground_truth()
        assert ga.position == gb.position and ga.orientation == gb.orientation
        assert ga.position[0] > 0.2
    finally:
        a.close()
        b.close()
