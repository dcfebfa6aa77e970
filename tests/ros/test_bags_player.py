"""The player node over real DDS: timing under --rate, offset/duration, topic selection,
remapping, /clock, latched topics for late subscribers, pause/resume and loop."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pytest
from ros_harness import python_node, spinning_node, wait_for

rclpy = pytest.importorskip("rclpy")

from rclpy.qos import DurabilityPolicy, QoSProfile  # noqa: E402

T0 = 5000 * 10**9  # bag time of the first message, ns


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from b2p2_core.bag import qos
    from b2p2_core.bag.writer import BagWriter, TopicSpec

    path = tmp_path_factory.mktemp("player") / "play"
    w = BagWriter(path)
    w.add_topic(TopicSpec("/p/a", "std_msgs/msg/String", [qos.make_profile()]))
    w.add_topic(TopicSpec("/p/latched", "std_msgs/msg/String", [qos.make_profile(depth=1, durability="transient_local")]))
    w.add_topic(TopicSpec("/p/skip", "std_msgs/msg/String", [qos.make_profile()]))
    w.write("/p/latched", serialize_message(String(data="latched!")), T0)
    for k in range(20):
        w.write("/p/a", serialize_message(String(data=str(k))), T0 + k * 100_000_000)
        w.write("/p/skip", serialize_message(String(data="no")), T0 + k * 100_000_000 + 1)
    w.close()
    return path


def _status_watch(node):
    from std_msgs.msg import String

    box: dict = {"all": []}

    def cb(msg):
        box["last"] = json.loads(msg.data)
        box["all"].append(box["last"])
    node.create_subscription(String, "player/status", cb, 10)
    return box


def test_player_timing_selection_remap_clock_latched(processes, bag: Path):
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    with spinning_node("bags_test_player") as (node, spin):
        got: list[tuple[float, str]] = []
        clocks: list[int] = []
        node.create_subscription(String, "/q/a", lambda m: got.append((time.monotonic(), m.data)), 50)
        node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), 50)
        status = _status_watch(node)
        proc = processes.start(python_node(
            "b2p2_control.nodes.player", str(bag), "--rate", "2", "--clock", "50", "--topics", "/p/a", "/p/latched",
            "--remap", "/p/a:=/q/a", "--start-offset", "0.5", "--duration", "1.0", "--wait-for-subscribers", "20",
            "--keep-alive", "30"), name="player")
        wait_for(lambda: status.get("last", {}).get("done"), 30, spin, what="playback done")
        wait_for(lambda: len(got) == 11, 5, spin, what="11 messages")
        assert [d for _t, d in got] == [str(k) for k in range(5, 16)]  # bag t = 0.5 .. 1.5 s
        span = got[-1][0] - got[0][0]
        # 1.0 s of bag time at rate 2 takes 0.5 s: the lower bound proves the rate is applied
        # (rate 1 would take 1.0 s, no pacing ~0); the upper one would only measure the machine
        print(f"player span for 1.0 s of bag at rate 2: {span:.3f} s (ideal 0.500)")
        assert span > 0.40, span
        assert node.count_publishers("/p/a") == 0 and node.count_publishers("/p/skip") == 0
        assert clocks and all(b >= a for a, b in zip(clocks, clocks[1:]))
        assert T0 + 500_000_000 <= min(clocks) and max(clocks) <= T0 + 1_500_000_000
        assert max(clocks) >= T0 + 1_400_000_000
        # a subscriber that comes after the end still gets the latched state
        latched: list[str] = []
        node.create_subscription(String, "/p/latched", lambda m: latched.append(m.data),
                                 QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        wait_for(lambda: latched == ["latched!"], 20, spin, what="latched message")
        assert proc.stop(signal.SIGINT) == 0


def test_player_pause_resume_loop(processes, bag: Path):
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    with spinning_node("bags_test_player2") as (node, spin):
        got: list[str] = []
        node.create_subscription(String, "/p/a", lambda m: got.append(m.data), 100)
        status = _status_watch(node)
        proc = processes.start(python_node("b2p2_control.nodes.player", str(bag), "--rate", "5", "--loop",
                                           "--start-paused", "--topics", "/p/a"), name="player2")

        def call(name: str) -> str:
            cli = node.create_client(Trigger, name)
            wait_for(cli.service_is_ready, 20, spin, what=name)
            fut = cli.call_async(Trigger.Request())
            wait_for(fut.done, 10, spin, what=f"{name} reply")
            return fut.result().message

        wait_for(lambda: len(status["all"]) >= 3, 20, spin, what="three status messages")
        assert all(s["paused"] and s["published"] == 0 for s in status["all"]) and got == []
        assert call("player/resume") == "playing"
        wait_for(lambda: len(got) >= 45, 20, spin, what="two loops and more")
        assert got[:20] == [str(k) for k in range(20)] and got[20:40] == got[:20]
        assert call("player/pause") == "paused"
        n = len(status["all"])
        wait_for(lambda: len(status["all"]) >= n + 3, 10, spin, what="status while paused")
        frozen = [s["published"] for s in status["all"][n + 1:]]
        assert len(set(frozen)) == 1 and status["all"][-1]["loops"] >= 2
        assert call("player/toggle_paused") == "playing"
        assert proc.stop(signal.SIGINT) == 0


def test_player_exits_non_zero_on_a_corrupt_chunk(processes, tmp_path: Path):
    """An exception in the playback thread is logged and ends the process (exit 1), no silent spin."""
    from mcap.reader import make_reader
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from b2p2_core.bag import qos
    from b2p2_core.bag.writer import BagWriter, TopicSpec

    path = tmp_path / "corrupt"
    w = BagWriter(path, chunk_size=200)
    w.add_topic(TopicSpec("/c/a", "std_msgs/msg/String", [qos.make_profile()]))
    for k in range(40):
        w.write("/c/a", serialize_message(String(data=f"message {k} " + "x" * 40)), T0 + k * 10_000_000)
    w.close()
    (mcap_file,) = path.glob("*.mcap")
    with open(mcap_file, "rb") as fh:
        chunks = sorted(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 4 and chunks[-1].compression == "zstd"
    raw = bytearray(mcap_file.read_bytes())
    # record header (9) + chunk fields (32) + "zstd" (4) + data length (8): the zstd frame magic
    at = chunks[-1].chunk_start_offset + 9 + 32 + 4 + 8
    assert raw[at:at + 4] == b"\x28\xb5\x2f\xfd"
    raw[at:at + 4] = b"\0\0\0\0"
    mcap_file.write_bytes(bytes(raw))

    with spinning_node("bags_test_player3") as (node, spin):
        got: list[str] = []
        node.create_subscription(String, "/c/a", lambda m: got.append(m.data), 100)
        proc = processes.start(python_node("b2p2_control.nodes.player", str(path), "--rate", "10",
                                           "--wait-for-subscribers", "20"), name="player3")
        wait_for(lambda: not proc.alive(), 30, spin, what="player exits after the corrupt chunk")
        assert proc.proc.returncode == 1, proc.output()
    assert "playback failed" in proc.output() and "[ERROR]" in proc.output()
    assert got and got[0] == "message 0 " + "x" * 40 and len(got) < 40  # played up to the bad chunk
