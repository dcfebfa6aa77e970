"""The test harness itself: isolation and the check that no process is left behind."""

from __future__ import annotations

import os
import signal
import sys

from ros_harness import Process, wait_for

# A child that starts a grandchild in a session of its own (out of reach of killpg), then waits.
_ESCAPE = (
    "import subprocess, sys, time\n"
    "subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)'], start_new_session=True)\n"
    "time.sleep(120)\n"
)


def _pgid(pid: int) -> int | None:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return int(fh.read().rsplit(")", 1)[1].split()[2])
    except OSError:
        return None


def test_leftover_check_finds_a_grandchild_that_left_the_process_group(tmp_path):
    p = Process([sys.executable, "-c", _ESCAPE], log=tmp_path / "escape.log")
    try:
        wait_for(lambda: any(_pgid(pid) not in (None, p.pid) for pid in p.leftovers()), 20,
                 what="the grandchild in a session of its own")
        p.stop()
        left = p.leftovers()
        assert len(left) == 1 and left[0] != p.pid, left  # the group is gone, the escaped one is not
    finally:
        for pid in p.leftovers():
            os.kill(pid, signal.SIGKILL)
    wait_for(lambda: not p.leftovers(), 10, what="the grandchild killed")


def test_a_stopped_well_behaved_child_leaves_nothing(tmp_path):
    p = Process([sys.executable, "-c", "import time; time.sleep(120)"], log=tmp_path / "plain.log")
    wait_for(lambda: p.leftovers() == [p.pid], 20, what="the child seen by its token")
    p.stop()
    assert p.leftovers() == []


def test_ros_isolation_is_set_before_rclpy():
    assert 1 <= int(os.environ["ROS_DOMAIN_ID"]) <= 100
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
