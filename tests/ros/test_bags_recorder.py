"""The recorder node over real DDS: latched / late / best-effort topics, pause, resume, split,
sim time, SIGINT and SIGKILL; bags read back by rosbags and mcap-ros2-support."""

from __future__ import annotations

import json
import signal
from pathlib import Path

import pytest
from ros_harness import python_node, spinning_node, wait_for

rclpy = pytest.importorskip("rclpy")

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402


def _recorder(processes, out: Path, *extra: str, name: str = "recorder"):
    return processes.start(python_node("b2p2_control.nodes.recorder", "-o", str(out), "--discovery-interval", "0.1",
                                       "--status-rate", "10", *extra), name=name)


class StatusWatch:
    def __init__(self, node) -> None:
        from b2p2_msgs.msg import RecorderStatus

        self.last = None
        node.create_subscription(RecorderStatus, "recorder/status", self._cb, 10)

    def _cb(self, msg) -> None:
        self.last = msg

    def topic(self, name: str):
        if self.last is None:
            return None
        return next((t for t in self.last.topics if t.topic == name), None)


def _call(node, spin, name: str) -> tuple[bool, str]:
    from std_srvs.srv import Trigger

    cli = node.create_client(Trigger, name)
    wait_for(cli.service_is_ready, 20, spin, what=f"{name} service")
    fut = cli.call_async(Trigger.Request())
    wait_for(fut.done, 20, spin, what=f"{name} response")
    return fut.result().success, fut.result().message


def _imu(k: int):
    from sensor_msgs.msg import Imu

    m = Imu()
    m.header.frame_id = f"m{k}"
    m.angular_velocity.x = float(k)
    return m


def test_recorder_latched_late_pause_resume_split(processes, tmp_path: Path):
    from std_msgs.msg import String

    bag = tmp_path / "bag"
    with spinning_node("bags_test_pub") as (node, spin):
        latched_qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        latched = node.create_publisher(String, "test/latched", latched_qos)
        latched.publish(String(data="hello, latched"))  # before the recorder exists
        rec = _recorder(processes, bag, "-e", "/test/.*")
        status = StatusWatch(node)
        wait_for(lambda: status.topic("/test/latched") is not None and status.topic("/test/latched").received >= 1,
                 30, spin, what="latched sample recorded")
        # a topic that appears after the recorder started, reliable; KEEP_ALL so that a burst
        # published faster than the recorder acknowledges is not overwritten in the writer cache
        late = node.create_publisher(type(_imu(0)), "test/late",
                                     QoSProfile(depth=400, history=HistoryPolicy.KEEP_ALL))
        wait_for(lambda: late.get_subscription_count() > 0, 20, spin, what="recorder subscribes to /test/late")
        for k in range(200):
            late.publish(_imu(k))
            spin(0.0)
        # a best-effort one
        be = node.create_publisher(String, "test/best_effort",
                                   QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        wait_for(lambda: be.get_subscription_count() > 0, 20, spin, what="recorder subscribes best effort")
        wait_for(lambda: status.topic("/test/late") is not None and status.topic("/test/late").written == 200,
                 20, spin, what="200 written")
        assert _call(node, spin, "recorder/pause") == (True, "paused")
        for k in range(200, 250):
            late.publish(_imu(k))
        wait_for(lambda: status.topic("/test/late").received == 250 and status.last.paused, 20, spin,
                 what="paused messages received")
        assert status.topic("/test/late").written == 200
        assert _call(node, spin, "recorder/resume") == (True, "recording")
        for k in range(250, 300):
            late.publish(_imu(k))
        ok, new_file = _call(node, spin, "recorder/split")
        assert ok and new_file.endswith("bag_1.mcap")
        for k in range(300, 320):
            late.publish(_imu(k))
        be.publish(String(data="best effort"))
        wait_for(lambda: status.topic("/test/late").written == 270 and status.topic("/test/best_effort") is not None
                 and status.topic("/test/best_effort").written >= 1, 20, spin, what="all written")
        assert status.topic("/test/late").lost == 0
        assert rec.stop(signal.SIGINT) == 0, rec.output()

    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as r:
        by_topic: dict[str, list] = {}
        for c, _t, raw in r.messages():
            by_topic.setdefault(c.topic, []).append(r.deserialize(raw, c.msgtype))
        qos = {c.topic: c.ext.offered_qos_profiles for c in r.connections}
    assert [m.data for m in by_topic["/test/latched"]] == ["hello, latched"]
    got = [int(m.angular_velocity.x) for m in by_topic["/test/late"]]
    assert got == list(range(200)) + list(range(250, 320))  # nothing lost, nothing while paused
    assert [m.data for m in by_topic["/test/best_effort"]] == ["best effort"]
    assert qos["/test/latched"][0].durability.name == "TRANSIENT_LOCAL"
    assert qos["/test/best_effort"][0].reliability.name == "BEST_EFFORT"
    from mcap_ros2.reader import read_ros2_messages

    files = sorted(bag.glob("*.mcap"))
    assert [f.name for f in files] == ["bag_0.mcap", "bag_1.mcap"]
    decoded = [m for f in files for m in read_ros2_messages(str(f))]
    assert len(decoded) == 1 + 270 + 1
    import yaml

    doc = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    lost = json.loads(doc["custom_data"]["b2p2.recorder.lost_messages"])
    assert lost == {"/test/latched": 0, "/test/late": 0, "/test/best_effort": 0}
    assert doc["message_count"] == 272 and len(doc["files"]) == 2


def test_recorder_sim_time_and_sigkill_repair(processes, tmp_path: Path):
    from rosgraph_msgs.msg import Clock

    bag = tmp_path / "simbag"
    with spinning_node("bags_test_sim") as (node, spin):
        clock = node.create_publisher(Clock, "/clock", 10)
        pub = node.create_publisher(type(_imu(0)), "test/sim", QoSProfile(depth=400, history=HistoryPolicy.KEEP_ALL))

        def tick(sec: int) -> None:
            c = Clock()
            c.clock.sec = sec
            clock.publish(c)

        rec = _recorder(processes, bag, "/test/sim", "--use-sim-time", "--chunk-interval", "0.2")
        status = StatusWatch(node)
        wait_for(lambda: pub.get_subscription_count() > 0 and clock.get_subscription_count() > 0, 30, spin,
                 what="recorder subscribed")
        tick(1000)
        wait_for(lambda: status.last is not None and status.last.header.stamp.sec == 1000, 20,
                 lambda t: (tick(1000), spin(t)), what="recorder on sim time")
        for k in range(400):
            if k % 100 == 0:
                tick(1000 + k // 100)
            pub.publish(_imu(k))
            spin(0.0)
        wait_for(lambda: status.topic("/test/sim") is not None and status.topic("/test/sim").written == 400, 20, spin,
                 what="400 written")
        flushed = status.last.bytes_written
        wait_for(lambda: status.last.bytes_written > flushed, 20, spin, what="last chunk on disk")
        rec.stop(signal.SIGKILL)

    from b2p2_core.bag.info import bag_info
    from b2p2_core.bag.reader import BagReader
    from b2p2_core.bag.repair import repair_bag

    info = bag_info(bag)
    assert info["torn_files"] == ["simbag_0.mcap"]
    torn = [m for m in BagReader(bag).messages() if m.topic == "/test/sim"]
    assert len(torn) == 400
    assert all(1000e9 <= m.log_time < 1010e9 for m in torn)  # sim time, not wall time
    report = repair_bag(bag)
    assert report.repaired and report.files[0].messages_recovered == 400
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as r:
        xs = [int(r.deserialize(raw, c.msgtype).angular_velocity.x) for c, _t, raw in r.messages()]
    assert xs == list(range(400))


def test_recorder_follows_a_new_best_effort_publisher(processes, tmp_path: Path):
    """A reliable subscription would never match a best-effort publisher: the recorder re-subscribes."""
    from std_msgs.msg import String

    bag = tmp_path / "mixed"
    with spinning_node("bags_test_mixed") as (node, spin):
        rel = node.create_publisher(String, "test/mixed", 10)
        rec = _recorder(processes, bag, "/test/mixed")
        status = StatusWatch(node)
        wait_for(lambda: rel.get_subscription_count() > 0, 30, spin, what="recorder subscribed (reliable)")
        rel.publish(String(data="from reliable"))
        wait_for(lambda: status.topic("/test/mixed") is not None and status.topic("/test/mixed").written == 1, 20,
                 spin, what="first message")
        be = node.create_publisher(String, "test/mixed", QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        wait_for(lambda: be.get_subscription_count() > 0, 30, spin, what="recorder re-subscribed best effort")
        be.publish(String(data="from best effort"))
        wait_for(lambda: status.topic("/test/mixed").written >= 2, 20, spin, what="second message")
        assert rec.stop(signal.SIGTERM) == 0  # SIGTERM closes the bag like SIGINT
    assert "re-subscribing" in rec.output()
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as r:
        got = [r.deserialize(raw, c.msgtype).data for c, _t, raw in r.messages()]
        profiles = [c.ext.offered_qos_profiles for c in r.connections][0]
    assert got == ["from reliable", "from best effort"]
    # the bag keeps the first discovery's profiles (rosbags matches channels by them) ...
    assert [p.reliability.name for p in profiles] == ["RELIABLE"]
    import yaml

    doc = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    changes = json.loads(doc["custom_data"]["b2p2.recorder.qos_changes"])
    # ... and notes the later publisher set
    assert sorted(p["reliability"] for p in changes["/test/mixed"][-1]) == ["best_effort", "reliable"]


def test_recorder_write_errors_throttled_counted_on_diagnostics(processes, tmp_path: Path):
    """A full disk (here RLIMIT_FSIZE: writes past 64 KiB fail with EFBIG) fails every message:
    the recorder goes on, logs the error at most every 5 s and counts it on /diagnostics."""
    import base64
    import os
    import shlex
    import sys

    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from std_msgs.msg import String

    bag = tmp_path / "full"
    cmd = " ".join(shlex.quote(a) for a in python_node(
        "b2p2_control.nodes.recorder", "-o", str(bag), "/test/full", "--discovery-interval", "0.1",
        "--status-rate", "10", "--chunk-size", "4096"))
    assert sys.executable in cmd
    log = tmp_path / "full.log"
    # the limit applies to the log file too: the log goes through a pipe to cat (no limit)
    rec = processes.start(["bash", "-c", f"(ulimit -f 64 && exec {cmd}) 2>&1 | cat > {shlex.quote(str(log))}"],
                          name="recorder_full")
    with spinning_node("bags_test_full") as (node, spin):
        diags: list = []
        node.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: diags.extend(s for s in m.status if "bag writer" in s.name), 50)
        status = StatusWatch(node)
        pub = node.create_publisher(String, "test/full", QoSProfile(depth=100, history=HistoryPolicy.KEEP_ALL))
        wait_for(lambda: pub.get_subscription_count() > 0, 30, spin, what="recorder subscribed")
        wait_for(lambda: any(d.level == DiagnosticStatus.OK for d in diags), 20, spin, what="diagnostics OK")
        payload = base64.b64encode(os.urandom(6000)).decode()  # ~8 KB that zstd cannot shrink
        for k in range(60):
            pub.publish(String(data=f"{k} {payload}"))
            spin(0.0)
        wait_for(lambda: status.topic("/test/full") is not None and status.topic("/test/full").received == 60, 20,
                 spin, what="60 received")

        def errors() -> int:
            return max((int(dict((v.key, v.value) for v in d.values)["write_errors"]) for d in diags), default=0)
        wait_for(lambda: errors() >= 40, 20, spin, what="write errors counted")
        err = [d for d in diags if d.level == DiagnosticStatus.ERROR]
        assert err and "File too large" in dict((v.key, v.value) for v in err[-1].values)["last_error"]
        assert status.topic("/test/full").written < 20
        assert rec.alive()  # the node goes on
        rec.stop(signal.SIGINT)
    out = log.read_text(errors="replace")
    assert out.count("write failed") <= 2, out  # throttled: not one line per message
    assert "write failed" in out


def test_recorder_excludes_topics_and_splits_by_duration_and_size(processes, tmp_path: Path):
    """`-a` with `-x REGEX` and `--exclude-topics`: excluded topics never subscribed nor in the bag;
    `--max-bag-duration` / `--max-bag-size` split into several files, each read on its own by
    mcap-ros2-support and all together by rosbags."""
    import base64
    import os
    import re

    import yaml
    from std_msgs.msg import String

    from b2p2_msgs.msg import RecorderStatus

    excluded = ["/test/skip_regex_a", "/test/skip_regex_b", "/test/skip_exact", "/diagnostics", "/recorder/status"]
    exclusions = ("-a", "-x", "/test/skip_regex_.*|/diagnostics", "--exclude-topics", "/test/skip_exact",
                  "/recorder/status", "--chunk-size", "4096")
    bags = {"duration": tmp_path / "by_duration", "size": tmp_path / "by_size"}
    with spinning_node("bags_test_split") as (node, spin):
        status: dict[str, RecorderStatus] = {}
        node.create_subscription(RecorderStatus, "recorder/status",
                                 lambda m: status.__setitem__(Path(m.bag_path).name, m), 10)
        # the excluded topics exist before the kept one, and are published all along
        skipped = [node.create_publisher(String, t, 10) for t in excluded[:3]]
        _recorder(processes, bags["duration"], *exclusions, "--max-bag-duration", "1.0", name="rec_duration")
        _recorder(processes, bags["size"], *exclusions, "--max-bag-size", "16384", name="rec_size")
        kept = node.create_publisher(String, "test/kept", QoSProfile(depth=1000, history=HistoryPolicy.KEEP_ALL))
        wait_for(lambda: kept.get_subscription_count() == 2, 30, spin, what="both recorders subscribe /test/kept")
        payload = base64.b64encode(os.urandom(1000)).decode()  # ~1.3 KB, hardly compressible
        sent = [0]

        def publish(t: float) -> None:
            kept.publish(String(data=f"{sent[0]} {payload}"))
            sent[0] += 1
            for p in skipped:
                p.publish(String(data="must not be recorded"))
            spin(t)

        def file_index(which: str) -> int:
            m = status.get(bags[which].name)
            found = re.search(r"_(\d+)\.mcap$", m.current_file) if m is not None else None
            return int(found.group(1)) if found else -1

        wait_for(lambda: file_index("duration") >= 1 and file_index("size") >= 2, 60, publish,
                 what="both bags split", context=lambda: f"files {file_index('duration')}, {file_index('size')}")
        assert sent[0] >= 10

        def written(which: str) -> int:
            m = status.get(bags[which].name)
            t = next((t for t in m.topics if t.topic == "/test/kept"), None) if m is not None else None
            return t.written if t is not None else -1

        wait_for(lambda: written("duration") == sent[0] and written("size") == sent[0], 30, spin,
                 what="every message written", context=lambda: f"{written('duration')}, {written('size')} of {sent[0]}")
        for which in bags:  # the exclusions held all along (the graph had them for seconds)
            assert {t.topic for t in status[bags[which].name].topics} == {"/test/kept"}, which
        assert [p.get_subscription_count() for p in skipped] == [0, 0, 0]
        for p in processes.items:
            assert p.stop(signal.SIGINT) == 0, p.output()

    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader

    expected = list(range(sent[0]))
    for which, bag in bags.items():
        files = sorted(bag.glob("*.mcap"), key=lambda f: int(re.search(r"_(\d+)\.mcap$", f.name).group(1)))
        assert len(files) >= (2 if which == "duration" else 3), (which, files)
        got = []
        for f in files:  # each file complete and readable on its own
            msgs = [(m.channel.topic, int(m.ros_msg.data.split()[0])) for m in read_ros2_messages(str(f))]
            assert msgs, f"{f.name} holds no message"
            assert {t for t, _ in msgs} == {"/test/kept"}, f.name
            got += [k for _, k in msgs]
        assert got == expected, which  # split without loss or duplicate, in order
        with AnyReader([bag]) as r:
            assert {c.topic for c in r.connections} == {"/test/kept"}
            assert [int(r.deserialize(raw, c.msgtype).data.split()[0]) for c, _t, raw in r.messages()] == expected
        doc = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert [Path(f["path"]).name for f in doc["files"]] == [f.name for f in files]
        assert sum(f["message_count"] for f in doc["files"]) == len(expected)
        if which == "duration":  # every file but the last spans about 1 s of log time
            spans = [f["duration"]["nanoseconds"] * 1e-9 for f in doc["files"][:-1]]
            assert all(s < 1.0 for s in spans), spans
        else:
            assert all(f.stat().st_size < 16384 + 3 * 4096 for f in files[:-1]), [f.stat().st_size for f in files]
