"""Session-wide test set-up: ROS isolation before anything imports rclpy."""

from __future__ import annotations

import os
import random
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ros_harness import Process, isolate_ros_environment, live_children  # noqa: E402

# A domain of our own per pytest process (xdist workers included), chosen at random in
# 1..100 so that concurrent runs on the machine do not see each other's nodes.
_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
isolate_ros_environment(random.Random(f"{os.getpid()}-{_worker}").randint(1, 100))


@pytest.fixture
def processes(tmp_path: Path):
    """Start child processes with ``processes.start(argv, name=...)``; all stopped at teardown."""

    class _Group:
        def __init__(self) -> None:
            self.items: list[Process] = []

        def start(self, argv, name: str = "proc", env: dict[str, str] | None = None) -> Process:
            p = Process(argv, env=env, log=tmp_path / f"{name}.log")
            self.items.append(p)
            return p

    group = _Group()
    yield group
    for p in reversed(group.items):
        p.stop()
    leftovers = [pid for pid in live_children() if pid in {p.pid for p in group.items}]
    assert not leftovers, f"processes left behind: {leftovers}"


def pytest_report_header(config):
    return f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} discovery={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}"
