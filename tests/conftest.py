"""Session-wide test set-up: ROS isolation before anything imports rclpy."""

from __future__ import annotations

import atexit
import fcntl
import os
import random
import signal
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ros_harness import Process, isolate_ros_environment  # noqa: E402

# A domain of our own per pytest process (xdist workers included): tried in a random order
# in 1..100, taken by an exclusive lock held for the whole session, so concurrent runs on
# the machine never share one (nor see each other's nodes).
_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")


def _claim_domain() -> tuple[int, object]:
    ids = list(range(1, 101))
    random.Random(f"{os.getpid()}-{_worker}").shuffle(ids)
    lock_dir = Path(os.environ.get("TMPDIR", "/tmp"))
    for i in ids:
        fh = open(lock_dir / f"b2p2-test-ros-domain-{i}.lock", "a")  # noqa: SIM115 (held all session)
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        return i, fh
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..100 (100 test sessions at once?)")


_DOMAIN, _DOMAIN_LOCK = _claim_domain()
isolate_ros_environment(_DOMAIN)


def pytest_sessionfinish(session, exitstatus) -> None:
    """A DDS participant of this pytest process whose teardown deadlocked (a test's node,
    b2p2_control.dds_teardown) would hang the interpreter's exit: end it there with the
    session's status instead."""
    teardown = sys.modules.get("b2p2_control.dds_teardown")
    if teardown is not None and teardown.deadlocked():
        print(f"pytest ({_worker}): a DDS participant's teardown deadlocked; exiting without it", file=sys.stderr)
        atexit.register(teardown.exit_status, int(exitstatus))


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
    # Everything the children started carries their token (another process group, a
    # network namespace: still found). Give late exits a deadline, then kill and fail.
    deadline = time.monotonic() + 20.0
    left = [pid for p in group.items for pid in p.leftovers()]
    while left and time.monotonic() < deadline:
        time.sleep(0.05)  # polling interval of a condition
        left = [pid for p in group.items for pid in p.leftovers()]
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert not left, f"processes left behind: {left} ({[p.argv[:3] for p in group.items]})"


def pytest_report_header(config):
    return f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} discovery={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}"
