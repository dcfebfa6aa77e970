"""End to end: the full node graph of the main job climbs a shortened stair by itself.

Simulator → serial drivers (on its pseudo-terminals) → stair climber → tension servo →
simulator, with the planner, teleop and the recorder running, started by the bringup
from the system file. Asserts the robot reached the top, no tension limit was violated,
the bag holds every expected topic and is read by an independent reader (rosbags), every
process (the non-required planner and teleop too) ran until the end, and the final
analysis wrote its report and plots and printed its summary.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from ros_harness import Process, installed_executable

pytest.importorskip("pybullet")
rosbags_reader = pytest.importorskip("rosbags.rosbag2")

# Every topic the sim graph publishes for sure (checked against the bag of a run).
EXPECTED_TOPICS = {
    "/clock", "/sim/ground_truth", "/sim/tension_events", "/joint_states", "/actuators/command",
    "/front_part/command", "/front_part/state", "/cmd_vel", "/ir/distance", "/ir/front_0", "/ir/front_1",
    "/ir/front_2", "/ir/front_3", "/ir/lateral_left", "/ir/lateral_right", "/imu/chassis", "/imu/front",
    "/sensor_board/status", "/sensor_board/joint_states", "/motors/status", "/stair_climber/state",
    "/recorder/status", "/diagnostics", "/emergency_stop",
}
# Latched topics published on events only: their channel is recorded (the publisher exists),
# messages only if the event happens.
EVENT_TOPICS = {"/sim/tension_events", "/emergency_stop"}
# Nodes that publish /diagnostics periodically: the prefix of their DiagnosticStatus names.
DIAGNOSING_NODES = {"b2p2_sim", "motor_driver", "sensor_board_driver", "tension_servo", "planner", "recorder"}
# Processes of the sim graph and a line each prints once it is up (regex on its log under logs/).
STARTUP_LINES = {
    "b2p2_sim": r"\[b2p2_sim\]: serial device motor_elongation_joint: ",
    "motor_driver": r"\[motor_driver\]: elongation_joint: board on \S+ answering",
    "sensor_board_driver": r"\[sensor_board_driver\]: sensor board: \S+ open",
    "tension_servo": r"\[tension_servo\]: tension servo at 100 Hz",
    "stair_climber": r"\[stair_climber\]: stair climber ready: ",
    "planner": r"\[planner\]: plan_path ready; named configurations: ",
    "teleop": r"\[teleop\]: teleop: enable button \d+",
    "recorder": r"\[recorder\]: bag \S+ \(recording\)",
    "climb_mission": r"\[climb_mission\]: climber engaged",
}


def _bringup(run_dir: Path, *extra: str) -> list[str]:
    exe = installed_executable("b2p2_control", "bringup")
    return [str(exe), "--mode", "sim", "--run-dir", str(run_dir), "--joystick", "no", *extra]


def test_full_graph_climbs_a_short_stair(tmp_path):
    run_dir = tmp_path / "run"
    # The shipped real-time factor: lockstep makes the outcome independent of the machine's load.
    proc = Process(_bringup(run_dir, "--set", "world=3x0.20x0.25", "--set", "steps=3",
                            "--set", "mission_timeout=120.0", "--timeout", "400"),
                   log=tmp_path / "bringup.log")
    code = proc.finish(timeout=480, stop_timeout=25)  # the bringup's own shutdown may take up to 16 s
    logs = "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-1500:]}"
                     for p in sorted((run_dir / "logs").glob("*.log")))
    assert code == 0, f"the mission failed (exit {code})\n{proc.output()[-3000:]}\n{logs}"

    # The bag: every expected topic, read back by rosbags (independent of our writer).
    from rosbags.highlevel import AnyReader

    with AnyReader([run_dir / "bag"]) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
        missing = EXPECTED_TOPICS - set(topics)
        assert not missing, f"topics missing from the bag: {sorted(missing)}"
        empty = [t for t in EXPECTED_TOPICS - EVENT_TOPICS if topics[t] == 0]
        assert not empty, f"topics recorded with no message: {empty}"
        truth = [c for c in reader.connections if c.topic == "/sim/ground_truth"]
        last = None
        for conn, _t, raw in reader.messages(connections=truth):
            last = reader.deserialize(raw, conn.msgtype)
        assert last is not None and last.steps_climbed >= 3 and not last.tipped_over
        diag = [c for c in reader.connections if c.topic == "/diagnostics"]
        reporters = set()
        for conn, _t, raw in reader.messages(connections=diag):
            reporters |= {s.name.split(":")[0] for s in reader.deserialize(raw, conn.msgtype).status}
        assert DIAGNOSING_NODES <= reporters, f"no /diagnostics from {sorted(DIAGNOSING_NODES - reporters)}"

    # Every process started, printed its start-up line and ran until the bringup stopped it:
    # the non-required planner and teleop too (their death would not stop the system).
    out = proc.output()
    for name, line in STARTUP_LINES.items():
        log = run_dir / "logs" / f"{name}.log"
        assert log.is_file(), f"{name} was not started\n{out[-3000:]}"
        assert re.search(line, log.read_text(errors="replace")), f"{name}: no {line!r} in its log\n{logs}"
    stopped = re.search(r"^bringup: stopped: (.*)$", out, re.M)
    assert stopped, out[-3000:]
    codes = dict(item.split("=", 1) for item in stopped.group(1).split(", "))
    assert set(codes) == set(STARTUP_LINES), codes
    assert codes["climb_mission"] == "0", codes
    # every process ended cleanly: no signal death (a segfault at shutdown), no traceback
    unclean = {k: v for k, v in codes.items() if v != "0"}
    assert not unclean, f"processes that did not end cleanly when the bringup stopped them: {unclean}"
    tracebacks = [p.name for p in (run_dir / "logs").glob("*.log") if "Traceback (most recent call last)"
                  in p.read_text(errors="replace")]
    assert not tracebacks, f"tracebacks in {tracebacks}\n{logs}"

    # The final analysis: its report, its plots, its summary on the bringup's output.
    analysis = run_dir / "analysis"
    report = json.loads((analysis / "report.json").read_text())
    assert report["tension"]["total_violations"] == 0, report["tension"]  # no tension limit violated
    assert report["steps_climbed"]["value"] >= 3 and not report["tipped_over"], report["steps_climbed"]
    import matplotlib.image

    for name in ("inclination.png", "cog_zmp.png"):
        png = analysis / name
        assert png.is_file(), f"analysis did not write {name}\n{out[-3000:]}"
        image = matplotlib.image.imread(png)
        assert image.ndim == 3 and image.shape[0] >= 200 and image.shape[1] >= 400, (name, image.shape)
        assert float(image.std()) > 0.01, f"{name} is blank"
        assert f"plot: {png}" in out, f"the analysis did not announce {name}\n{out[-3000:]}"
    assert f"steps climbed: {report['steps_climbed']['value']} (" in out, out[-3000:]
    printed = re.findall(r"^MT\d+: [\d.]+-[\d.]+ s  max β ", out, re.M)
    assert printed and len(printed) == len(report["mass_transfers"]), f"mass transfers not summarised\n{out[-3000:]}"
    assert "tension-limit violations: 0" in out and f"report: {analysis / 'report.json'}" in out, out[-3000:]
    assert "analysis failed" not in out, out[-3000:]


def test_full_graph_goes_up_a_short_stair_turns_around_and_comes_back_down(tmp_path):
    # mission=up_and_down: climb, the climber's DONE at the top, half a turn in place on the
    # top landing (stair_climber/turn_around), the descent; climb_mission judges each leg
    run_dir = tmp_path / "run"
    proc = Process(_bringup(run_dir, "--set", "world=3x0.20x0.25", "--set", "steps=3", "--set", "mission=up_and_down",
                            "--set", "mission_timeout=120.0", "--timeout", "500"),
                   log=tmp_path / "bringup.log")
    code = proc.finish(timeout=560, stop_timeout=25)
    logs = "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-1500:]}"
                     for p in sorted((run_dir / "logs").glob("*.log")))
    assert code == 0, f"the mission failed (exit {code})\n{proc.output()[-3000:]}\n{logs}"
    verdict = json.loads((run_dir / "mission.json").read_text())
    assert verdict["outcome"] == "bottom" and verdict["direction"] == "up_and_down", verdict
    assert [(g["leg"], g["outcome"]) for g in verdict["legs"]] == [("up", "top"), ("turn", "turned"),
                                                                   ("down", "bottom")], verdict
    assert "the climber says DONE" in verdict["legs"][0]["message"]
    assert verdict["steps_climbed"] == 3 and verdict["steps_descended"] == 3 and not verdict["tipped_over"]
    assert verdict["max_yaw_deg"] < 10.0, verdict  # the descent square to the stair after the turn
    tracebacks = [p.name for p in (run_dir / "logs").glob("*.log") if "Traceback (most recent call last)"
                  in p.read_text(errors="replace")]
    assert not tracebacks, f"tracebacks in {tracebacks}\n{logs}"
    climber = (run_dir / "logs" / "stair_climber.log").read_text(errors="replace")
    # the turn ends on the first tick past half a turn by the odometry
    turned = re.search(r"turned around: (\d+) deg by the track odometry", climber)
    assert turned and 180 <= int(turned.group(1)) <= 185 and "to descend" in climber, climber[-2000:]
    # the analysis splits the bag into the climb's phases, the turn and the descent's, with a
    # descent transfer (the chassis tipping further nose-down over a nosing) per step going down
    report = json.loads((run_dir / "analysis" / "report.json").read_text())
    names = [ph["name"] for ph in report["phases"]]
    assert names[0] == "A1 approach" and names[-3:] == ["TA turn around", "D1 top edge", "D2 going down"], names
    assert report["steps_descended"] == {"value": 3, "source": "sim/ground_truth"}
    dts = report["descent_transfers"]
    assert 2 <= len(dts) <= 4 and all(d["min_inclination"] < -10.0 for d in dts), dts
    assert all("min_stability_margin" in d for d in dts)
    d2 = next(ph for ph in report["phases"] if ph["name"] == "D2 going down")
    assert all(d2["start"] - 5.0 <= d["start"] <= d2["end"] for d in dts)
    assert report["mass_transfers"] and all(m["end"] < d2["start"] for m in report["mass_transfers"])
    out = proc.output()
    assert re.search(r"^DT1: [\d.]+-[\d.]+ s  min β -", out, re.M) and "steps descended: 3 (" in out, out[-3000:]
