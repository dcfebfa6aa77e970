"""End to end: the full node graph of the main job climbs a shortened stair by itself.

Simulator → serial drivers (on its pseudo-terminals) → stair climber → tension servo →
simulator, with the planner, teleop and the recorder running, started by the bringup
from the system file. Asserts the robot reached the top, no tension limit was violated,
and the bag holds every expected topic and is read by an independent reader (rosbags).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from ros_harness import ROOT, Process, installed_executable

pytest.importorskip("pybullet")
rosbags_reader = pytest.importorskip("rosbags.rosbag2")

EXPECTED_TOPICS = {
    "/clock", "/sim/ground_truth", "/sim/tension_events", "/joint_states", "/actuators/command",
    "/front_part/command", "/front_part/state", "/cmd_vel", "/ir/distance", "/ir/front_0", "/ir/front_3",
    "/ir/lateral_left", "/imu/chassis", "/imu/front", "/sensor_board/status", "/motors/status",
    "/stair_climber/state", "/recorder/status",
}


def _bringup(run_dir: Path, *extra: str) -> list[str]:
    exe = installed_executable("b2p2_control", "bringup")
    return [str(exe), "--mode", "sim", "--run-dir", str(run_dir), "--joystick", "no", *extra]


def test_full_graph_climbs_a_short_stair(tmp_path):
    run_dir = tmp_path / "run"
    # rtf 0.5: half real time gives every node twice the CPU headroom on a 2-core CI machine.
    proc = Process(_bringup(run_dir, "--set", "world=3x0.20x0.25", "--set", "steps=3", "--set", "rtf=0.5",
                            "--set", "mission_timeout=120.0", "--timeout", "400"),
                   log=tmp_path / "bringup.log")
    try:
        code = proc.proc.wait(timeout=480)
    except subprocess.TimeoutExpired:
        proc.stop(timeout=25)
        pytest.fail("bringup did not finish\n" + proc.output()[-3000:])
    finally:
        proc.stop(timeout=25)  # the bringup's own shutdown may take up to 16 s
    logs = "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-1500:]}"
                     for p in sorted((run_dir / "logs").glob("*.log")))
    assert code == 0, f"the mission failed (exit {code})\n{proc.output()[-3000:]}\n{logs}"

    # The bag: every expected topic, read back by rosbags (independent of our writer).
    from rosbags.highlevel import AnyReader

    with AnyReader([run_dir / "bag"]) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
        missing = EXPECTED_TOPICS - set(topics)
        assert not missing, f"topics missing from the bag: {sorted(missing)}"
        empty = [t for t in EXPECTED_TOPICS if topics[t] == 0 and t != "/sim/tension_events"]
        assert not empty, f"topics recorded with no message: {empty}"
        truth = [c for c in reader.connections if c.topic == "/sim/ground_truth"]
        last = None
        for conn, _t, raw in reader.messages(connections=truth):
            last = reader.deserialize(raw, conn.msgtype)
        assert last is not None and last.steps_climbed >= 3 and not last.tipped_over

    # No tension limit violated, per the simulator's events and the analysis report.
    report = json.loads((run_dir / "analysis" / "report.json").read_text())
    assert report["tension"]["total_violations"] == 0, report["tension"]
