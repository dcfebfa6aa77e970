"""The bringup never joins a DDS domain where a node of its system already runs."""

from __future__ import annotations

import os
import subprocess

import pytest
from ros_harness import installed_executable, spinning_node

pytest.importorskip("rclpy")


def test_a_busy_explicit_domain_is_refused_before_anything_starts(tmp_path):
    """Another system's motor_driver in the domain given with --domain-id: the bringup says
    which node holds it and exits 2 without starting a process (two motor drivers on one
    joint_states would feed the servo two interleaved streams)."""
    domain = os.environ["ROS_DOMAIN_ID"]  # this test session's own domain
    run_dir = tmp_path / "run"
    with spinning_node("motor_driver") as (_node, spin):
        spin(0.01)
        done = subprocess.run([str(installed_executable("b2p2_control", "bringup")), "--mode", "sim",
                               "--joystick", "no", "--domain-id", domain, "--run-dir", str(run_dir),
                               "--timeout", "60"],
                              capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert done.returncode == 2, done.stdout + done.stderr
    assert f"DDS domain {domain} already runs motor_driver" in done.stderr
    assert "another --domain-id" in done.stderr
    assert "started" not in done.stdout and not (run_dir / "logs").exists()
