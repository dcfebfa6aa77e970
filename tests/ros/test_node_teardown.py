"""The end of a node's process when its stop or its DDS teardown hangs (node_runtime, dds_teardown).

Real rclpy nodes in processes of their own: a stop that hangs says where (every thread's
stack); a teardown that hangs after close() ends the process; a DDS participant whose
teardown deadlocks (Fast DDS, see b2p2_control.dds_teardown) is left behind and the process
ends by itself, with its exit status, within DDS_TEARDOWN_S.
"""

from __future__ import annotations

import re
import signal
import sys

import pytest
from ros_harness import wait_for

pytest.importorskip("rclpy")

HANGING_NODE = """
import sys, threading
from rclpy.node import Node
from b2p2_control import node_runtime

node_runtime.STUCK_STOP_S = 0.5
release = threading.Event()


class Hanging(Node):
    def __init__(self):
        super().__init__("hanging_close")
        self.get_logger().info("hanging node up")

    def close(self):
        release.wait(30.0)  # a close that never ends (until the test kills the process)


sys.exit(node_runtime.run_node(Hanging, sys.argv))
"""


def test_a_stop_that_hangs_dumps_every_threads_stack(processes, tmp_path):
    """A node whose stop never ends (here its close) writes every thread's Python stack to its
    log STUCK_STOP_S after the stop began, so the hang says where before it is killed."""
    script = tmp_path / "hanging_node.py"
    script.write_text(HANGING_NODE)
    node = processes.start([sys.executable, str(script)], name="hanging")
    wait_for(lambda: "hanging node up" in node.output(), 30.0, what="hanging node up")
    node.send_signal(signal.SIGINT)
    wait_for(lambda: "in close" in node.output(), 15.0, what="stack dump naming close()")
    assert node.alive(), "the node was meant to hang in close()"
    out = node.output()
    assert "SIGINT received: stopping" in out, out[-2000:]
    assert "run_node" in out and "hanging_node.py" in out, out[-2000:]
    node.stop(signal.SIGKILL)  # it would hang until the harness's SIGINT timeout


HANGING_TEARDOWN = """
import sys, time
from rclpy.node import Node
from b2p2_control import node_runtime

node_runtime.STUCK_EXIT_S = 1.0


class HangsInDestroy(Node):
    def __init__(self):
        super().__init__("hanging_teardown")
        self.get_logger().info("hanging node up")

    def close(self):
        self.get_logger().info("closed: nothing left to save")

    def destroy_node(self):
        time.sleep(3600)  # a teardown that never ends (a DDS entity that never goes)


sys.exit(node_runtime.run_node(HangsInDestroy, sys.argv))
"""


def test_a_teardown_that_hangs_after_close_ends_the_process(processes, tmp_path):
    """Once close() is done, a teardown that hangs (in rclpy's destroy_node here) ends the
    process STUCK_EXIT_S later, exit status 1 and every thread's stack in its log, instead of
    keeping it alive (an orphan if its bringup was killed)."""
    script = tmp_path / "hanging_teardown.py"
    script.write_text(HANGING_TEARDOWN)
    node = processes.start([sys.executable, str(script)], name="hanging_teardown")
    wait_for(lambda: "hanging node up" in node.output(), 30.0, what="hanging node up")
    node.send_signal(signal.SIGINT)
    wait_for(lambda: not node.alive(), 20.0, what="the process to end by itself")
    out = node.output()
    assert node.proc.returncode == 1, out[-2000:]
    assert "closed: nothing left to save" in out and "in destroy_node" in out, out[-2000:]


DEADLOCKED_PARTICIPANT = """
import atexit, sys, threading
from rclpy.node import Node
from std_msgs.msg import String
from b2p2_control import dds_teardown, node_runtime

# the participant's teardown never returns, as in Fast DDS's deadlock; the watchdog's exit comes
# far later than the bounded teardown's
dds_teardown.DDS_TEARDOWN_S = 1.0
node_runtime.STUCK_EXIT_S = 60.0
dds_teardown._rcl_node_fini = lambda _pointer: threading.Event().wait()
FAIL_IN_CLOSE = sys.argv[1] == "fail"
atexit.register(print, "interpreter exit", flush=True)  # not reached: that exit would hang


class Node_(Node):
    def __init__(self):
        super().__init__("deadlocked_participant")
        self.pub = self.create_publisher(String, "chatter", 10)
        self.get_logger().info("node up")

    def close(self):
        self.pub.publish(String(data="last words"))
        self.get_logger().info("closed: nothing left to save")
        if FAIL_IN_CLOSE:
            raise RuntimeError("close failed")


sys.exit(node_runtime.run_node(Node_, sys.argv[1:]))
"""


@pytest.mark.parametrize("close", ["ok", "fail"])
def test_a_deadlocked_participant_teardown_ends_the_process_with_its_status(processes, tmp_path, close):
    """The node and its entities go, the participant's teardown never returns: the process
    says so and ends by itself DDS_TEARDOWN_S later (long before the watchdog's STUCK_EXIT_S),
    with the status of its stop: 0 after a clean one, 1 and the traceback after a failed close()."""
    script = tmp_path / "deadlocked_participant.py"
    script.write_text(DEADLOCKED_PARTICIPANT)
    node = processes.start([sys.executable, str(script), close], name=f"deadlocked_participant_{close}")
    wait_for(lambda: "node up" in node.output(), 30.0, what="node up")
    node.send_signal(signal.SIGTERM)
    wait_for(lambda: not node.alive(), 30.0, what="the process to end by itself")
    out = node.output()
    assert "closed: nothing left to save" in out, out[-2000:]
    assert "DDS participant teardown still running after 1 s" in out, out[-2000:]
    assert "Timeout (" not in out, out[-2000:]  # not the watchdog's exit
    assert "interpreter exit" not in out, out[-2000:]  # nor the interpreter's, which would hang
    if close == "ok":
        assert node.proc.returncode == 0, out[-2000:]
        assert "Traceback" not in out, out[-2000:]
    else:
        assert node.proc.returncode == 1, out[-2000:]
        assert "RuntimeError: close failed" in out, out[-2000:]


CLEAN_STOP = """
import atexit, os, sys
from rclpy.node import Node
from std_msgs.msg import String
from b2p2_control import dds_teardown, node_runtime

atexit.register(print, "interpreter exit", flush=True)
threads = lambda: len(os.listdir("/proc/self/task"))  # DDS's threads are the participant's
_release = dds_teardown.ParticipantKeeper.release


def counted_release(self, timeout_s=None):
    before = threads()
    released = _release(self, timeout_s)
    print(f"threads: {before} before the keeper's release, {threads()} after", flush=True)
    return released


dds_teardown.ParticipantKeeper.release = counted_release


class Plain(Node):
    def __init__(self):
        super().__init__("plain_stop")
        self.create_subscription(String, "chatter", lambda _m: None, 10)
        self.get_logger().info("node up")


code = node_runtime.run_node(Plain, sys.argv)
print(f"deadlocked: {dds_teardown.deadlocked()}", flush=True)
sys.exit(code)
"""


def test_a_clean_stop_releases_the_participant_last_and_in_time(processes, tmp_path):
    """No deadlock: the participant outlives the node and goes with the keeper, within
    DDS_TEARDOWN_S; rclpy shuts down, the interpreter ends normally (0, nothing said about DDS)."""
    script = tmp_path / "clean_stop.py"
    script.write_text(CLEAN_STOP)
    node = processes.start([sys.executable, str(script)], name="clean_stop")
    wait_for(lambda: "node up" in node.output(), 30.0, what="node up")
    assert node.stop(signal.SIGINT) == 0, node.output()[-2000:]
    out = node.output()
    assert "deadlocked: False" in out and "still running" not in out and "teardown failed" not in out, out[-2000:]
    assert "interpreter exit" in out, out[-2000:]
    before, after = map(int, re.search(r"threads: (\d+) before the keeper's release, (\d+) after", out).groups())
    assert after <= before - 3, out[-2000:]  # the participant's threads went in the release, not before
