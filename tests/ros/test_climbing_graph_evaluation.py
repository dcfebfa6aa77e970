"""evaluate_climber --simulator graph: stairs through whole sim-mode systems, judged by climb_mission.

Two stairs, one after the other, each through the bringup's real processes: a low stair the
climber takes, and a 0.30 m curb it cannot, where the climber must stop the robot at its
tip-over margin and the robot stay upright. The table, the verdict files and each run's bag
and analysis are checked.
"""

from __future__ import annotations

import json
import os
import re

import pytest
from ros_harness import Process, installed_executable

pytest.importorskip("pybullet")


def test_graph_evaluation_of_a_climb_and_a_safe_abort(tmp_path):
    exe = installed_executable("b2p2_control", "evaluate_climber")
    runs = tmp_path / "runs"
    proc = Process([exe, "--simulator", "graph", "--stair", "2x0.10x0.30", "--stair", "1x0.30x1.0",
                    "--runs-dir", str(runs), "--domain", os.environ["ROS_DOMAIN_ID"], "--timeout", "60"],
                   log=tmp_path / "evaluate.log")
    code = proc.finish(timeout=400, stop_timeout=40)
    out = proc.output()
    assert code == 0, out[-3000:]
    rows = {m.group(1): m for m in re.finditer(r"^(\S+)\s+(\d+)\s+(\d+)\s+(\S+)\s+([\d.]+)°.*\[(\d)/2\]$", out, re.M)}
    assert set(rows) == {"2x0.10x0.30", "1x0.30x1.0"}, out
    assert rows["2x0.10x0.30"].group(4) == "OK" and rows["2x0.10x0.30"].group(3) == "2", out
    assert rows["1x0.30x1.0"].group(4) == "ABORTED", out
    assert "success 1/2 (50.0 %), tip-overs 0, aborted by the safety layer (stopped upright) 1, wall" in out
    assert re.search(r"heading: max \|yaw\| median [\d.]+° \(worst [\d.]+°\), lateral drift median", out), out
    assert re.search(r"^wall time \d+ s$", out, re.M)

    climbed, aborted = sorted(runs.glob("stairs/*"))
    verdict = json.loads((climbed / "mission.json").read_text())
    assert verdict["outcome"] == "top" and verdict["steps_climbed"] == 2 and not verdict["tipped_over"]
    verdict = json.loads((aborted / "mission.json").read_text())
    assert verdict["outcome"] == "fault" and not verdict["tipped_over"], verdict
    assert "stopped upright" in verdict["message"] and "tip-over margin" in verdict["message"]
    for run in (climbed, aborted):
        assert (run / "world.yaml").is_file() and any((run / "bag").glob("*.mcap"))
        report = json.loads((run / "analysis" / "report.json").read_text())
        assert report["inclination"]["max"] > 5.0


def test_graph_evaluation_of_a_descent(tmp_path):
    # --descend: the robot starts on the top landing facing down; the climber engaged to
    # descend (climb_mission's mission down) brings it to the bottom, judged from ground truth
    exe = installed_executable("b2p2_control", "evaluate_climber")
    runs = tmp_path / "runs"
    proc = Process([exe, "--simulator", "graph", "--descend", "--stair", "3x0.17x0.28",
                    "--runs-dir", str(runs), "--domain", os.environ["ROS_DOMAIN_ID"], "--timeout", "60"],
                   log=tmp_path / "evaluate.log")
    code = proc.finish(timeout=300, stop_timeout=40)
    out = proc.output()
    assert code == 0, out[-3000:]
    row = re.search(r"^3x0.17x0.28\s+3\s+(\d+)\s+(\S+)\s+(-[\d.]+)°.*\[1/1\]$", out, re.M)
    assert row and row.group(1) == "3" and row.group(2) == "OK", out
    assert float(row.group(3)) < -10.0  # the peak inclination of a descent is nose-down
    assert "success 1/1 (100.0 %), tip-overs 0" in out
    (run,) = runs.glob("stairs/*")
    world = (run / "world.yaml").read_text()
    assert "start: top" in world
    verdict = json.loads((run / "mission.json").read_text())
    assert verdict["outcome"] == "bottom" and verdict["direction"] == "down", verdict
    assert verdict["steps_descended"] == 3 and verdict["steps_climbed"] == 0 and not verdict["tipped_over"]
    assert verdict["max_nose_down_deg"] > 10.0 and verdict["max_yaw_deg"] < 5.0, verdict
