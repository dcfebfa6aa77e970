"""BagWriter output read back by independent readers (rosbags, mcap-ros2-support), split, repair."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader

from b2p2_core.bag import qos
from b2p2_core.bag.info import bag_info, format_info
from b2p2_core.bag.msgdefs import DefinitionNotFound, message_definition, type_hash
from b2p2_core.bag.reader import BagReader, is_complete, scan_stream
from b2p2_core.bag.repair import repair_bag
from b2p2_core.bag.selection import TopicSelection, parse_remaps
from b2p2_core.bag.sequence import SequenceTracker
from b2p2_core.bag.synthetic import _typestore
from b2p2_core.bag.writer import BagWriter, TopicSpec


@pytest.fixture(scope="module")
def ts():
    return _typestore()


def _imu(ts, k: int) -> bytes:
    T = ts.types
    h = T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](k, 7), f"imu_{k}")
    m = T["sensor_msgs/msg/Imu"](h, T["geometry_msgs/msg/Quaternion"](0.0, 0.1, 0.0, 0.99), np.zeros(9),
                                 T["geometry_msgs/msg/Vector3"](k, 0, 0), np.zeros(9),
                                 T["geometry_msgs/msg/Vector3"](0, 0, 9.8), np.zeros(9))
    return bytes(ts.serialize_cdr(m, "sensor_msgs/msg/Imu"))


def _climber(ts, k: int) -> bytes:
    T = ts.types
    h = T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](k, 0), "")
    m = T["b2p2_msgs/msg/ClimberState"](h, 2, True, False, "engaged by test", 0.4, 0.1, -0.2, 0.13, k, "net v1")
    return bytes(ts.serialize_cdr(m, "b2p2_msgs/msg/ClimberState"))


def _write(path: Path, ts, n: int = 300, **kw) -> BagWriter:
    w = BagWriter(path, **kw)
    w.add_topic(TopicSpec("/imu/chassis", "sensor_msgs/msg/Imu", [qos.make_profile(depth=5, reliability="best_effort")]))
    w.add_topic(TopicSpec("/stair_climber/state", "b2p2_msgs/msg/ClimberState",
                          [qos.make_profile(depth=1, durability="transient_local")]))
    for k in range(n):
        t = 1_000_000_000 * 100 + k * 10_000_000
        w.write("/imu/chassis", _imu(ts, k), t, t - 1000, sequence=k + 1)
        if k % 10 == 0:
            w.write("/stair_climber/state", _climber(ts, k), t + 1)
    return w


def test_schema_text_has_dependencies_and_installed_hash():
    d = message_definition("b2p2_msgs/msg/RecorderStatus")
    assert d.dependencies == ("std_msgs/Header", "builtin_interfaces/Time", "b2p2_msgs/TopicStatistics")
    assert d.text.count("=" * 80) == 3 and "MSG: b2p2_msgs/TopicStatistics\n" in d.text
    assert d.type_hash.startswith("RIHS01_") and len(d.type_hash) == 7 + 64
    assert type_hash("sensor_msgs", "Imu") == message_definition("sensor_msgs/Imu").type_hash
    with pytest.raises(DefinitionNotFound):
        message_definition("no_such_pkg/msg/Nothing")


def test_rosbags_and_mcap_ros2_read_everything(tmp_path: Path, ts):
    bag = tmp_path / "b"
    _write(bag, ts).close()
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    # rosbags with no type store given: the types come from the bag's own schemas
    with AnyReader([bag]) as r:
        conns = {c.topic: c for c in r.connections}
        assert conns["/imu/chassis"].msgcount == 300 and conns["/stair_climber/state"].msgcount == 30
        assert conns["/imu/chassis"].digest == message_definition("sensor_msgs/msg/Imu").type_hash
        seen = 0
        for c, _t, raw in r.messages():
            msg = r.deserialize(raw, c.msgtype)
            if c.topic == "/stair_climber/state":
                assert msg.reason == "engaged by test" and msg.controller == "net v1"
            else:
                assert msg.angular_velocity.x == msg.header.stamp.sec
            seen += 1
        assert seen == 330
    with Reader(bag) as r:
        q = {c.topic: c.ext.offered_qos_profiles[0] for c in r.connections}
        assert q["/stair_climber/state"].durability.name == "TRANSIENT_LOCAL"
        assert q["/imu/chassis"].reliability.name == "BEST_EFFORT"
    from mcap_ros2.reader import read_ros2_messages

    decoded = list(read_ros2_messages(str(bag / "b_0.mcap")))
    assert len(decoded) == 330
    imu = [d for d in decoded if d.channel.topic == "/imu/chassis"]
    assert [d.ros_msg.header.frame_id for d in imu[:3]] == ["imu_0", "imu_1", "imu_2"]
    assert imu[5].publish_time_ns == imu[5].log_time_ns - 1000 and imu[5].sequence_count == 6


def test_mcap_records_follow_the_ros2_profile(tmp_path: Path, ts):
    bag = tmp_path / "p"
    _write(bag, ts, n=20).close()

    with open(bag / "p_0.mcap", "rb") as f:
        r = make_reader(f)
        assert r.get_header().profile == "ros2"
        s = r.get_summary()
        assert {x.encoding for x in s.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in s.channels.values()} == {"cdr"}
        for c in s.channels.values():
            assert set(c.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert qos.parse_profiles(c.metadata["offered_qos_profiles"])
        assert all(ci.compression == "zstd" for ci in s.chunk_indexes)
        md = {m.name: m.metadata for m in r.iter_metadata()}
    inner = yaml.safe_load(md["rosbag2"]["serialized_metadata"])
    assert inner["message_count"] == 22 and inner["storage_identifier"] == "mcap"
    doc = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert doc["version"] == 9 and doc["relative_file_paths"] == ["p_0.mcap"] and doc["message_count"] == 22
    info = bag_info(bag)
    assert info["message_count"] == 22
    text = format_info(info)
    assert "Topic: /stair_climber/state" in text and "latched" in text


def test_split_by_size_and_duration(tmp_path: Path, ts):
    w = _write(tmp_path / "s", ts, n=600, max_file_size=20_000, chunk_size=4_000, compression="none")
    w.close()
    files = sorted((tmp_path / "s").glob("*.mcap"))
    assert len(files) >= 5  # ~200 kB of messages
    # split once past the limit: limit + one open chunk + the summary (which repeats the ~9 kB schemas)
    assert all(f.stat().st_size < 20_000 + 4_000 + 12_000 for f in files)
    r = BagReader(tmp_path / "s")
    assert r.message_count == 660
    times = [m.log_time for m in r.messages()]
    assert times == sorted(times) and len(times) == 660
    w2 = _write(tmp_path / "d", ts, n=600, max_file_duration=2.0)  # 6 s of messages
    w2.close()
    doc = yaml.safe_load((tmp_path / "d" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(doc["files"]) == 3
    assert all(f["duration"]["nanoseconds"] < 2_000_000_000 for f in doc["files"])
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "d"]) as ar:
        assert sum(1 for _ in ar.messages()) == 660


def test_torn_file_reads_to_last_chunk_and_repairs(tmp_path: Path, ts):
    bag = tmp_path / "k"
    w = _write(bag, ts, n=200, chunk_interval=1e9)
    w.add_topic(TopicSpec("/empty", "std_msgs/msg/String", [qos.make_profile()]))  # declared, no message
    w.flush()  # everything so far is in completed chunks
    for k in range(50):  # these stay in the open chunk: lost with the process
        w.write("/imu/chassis", _imu(ts, 1000 + k), 10**12 + k, 10**12 + k)
    torn = tmp_path / "torn"
    shutil.copytree(bag, torn)  # the state a SIGKILL leaves on disk
    (torn / "metadata.yaml").unlink(missing_ok=True)
    mc = torn / "k_0.mcap"
    mc.write_bytes(mc.read_bytes() + b"\x06\x99\x00\x00")  # plus a torn record header
    w.close()
    assert not is_complete(mc)
    scan = scan_stream(mc)
    assert scan.message_count == 220 and scan.error
    assert BagReader(mc).message_count == 220
    report = repair_bag(torn)
    assert report.repaired and report.message_count == 220
    assert report.files[0].messages_recovered == 220 and report.files[0].bytes_dropped == 4
    assert (torn / "k_0.mcap.torn").exists() and is_complete(mc)
    with open(mc, "rb") as fh:
        summary = make_reader(fh).get_summary()
    chans = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert chans == {"/imu/chassis": "sensor_msgs/msg/Imu", "/stair_climber/state": "b2p2_msgs/msg/ClimberState",
                     "/empty": "std_msgs/msg/String"}  # the message-less channel is kept too
    assert len(summary.schemas) == 3
    from rosbags.highlevel import AnyReader

    with AnyReader([torn]) as ar:
        n = sum(1 for c, t, raw in ar.messages() if ar.deserialize(raw, c.msgtype) is not None)
    assert n == 220
    # repairing a complete bag changes nothing
    again = repair_bag(torn)
    assert not again.repaired and again.message_count == 220


def test_writer_refuses_existing_bag_and_unknown_topic(tmp_path: Path, ts):
    _write(tmp_path / "e", ts, n=1).close()
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path / "e")
    w = BagWriter(tmp_path / "f")
    with pytest.raises(KeyError):
        w.write("/nope", b"\x00\x01\x00\x00", 1)
    with pytest.raises(ValueError):
        BagWriter(tmp_path / "g", compression="lz5")
    w.close()


def test_qos_profiles_round_trip_and_adaptation():
    p = qos.make_profile(depth=3, reliability="RELIABLE", durability=1, deadline={"sec": 1, "nsec": 5})
    assert p["durability"] == "transient_local" and p["deadline"] == {"sec": 1, "nsec": 5}
    assert p["lifespan"] == qos.INFINITE
    assert qos.parse_profiles(qos.dump_profiles([p])) == [p]
    assert qos.parse_profiles("::garbage::") == [] and qos.parse_profiles("") == []
    latched = qos.make_profile(durability="transient_local")
    be = qos.make_profile(reliability="best_effort")
    a = qos.adapted_profile([latched, latched])
    assert (a["reliability"], a["durability"]) == ("reliable", "transient_local")
    a = qos.adapted_profile([latched, be])
    assert (a["reliability"], a["durability"]) == ("best_effort", "volatile")
    assert qos.is_latched([latched]) and not qos.is_latched([latched, be]) and not qos.is_latched([])


def test_sequence_tracker_counts_gaps_not_late_joins():
    s = SequenceTracker()
    for x in [5, 6, 7, 9, 10, 14, None]:
        s.add(x)
    assert (s.lost, s.before_match, s.unavailable) == (4, 4, 1)
    two = SequenceTracker(publishers=2)
    for x in [1, 1, 2, 2, 4, 3, 5, 4]:  # A: 1 2 4 5 (3 lost), B: 1 2 3 4
        two.add(x)
    assert two.lost == 1 and two.before_match == 0


def test_topic_selection():
    sel = TopicSelection(exclude_regex=r".*/status")
    assert sel.wants("/imu/chassis") and not sel.wants("/sensor_board/status") and not sel.wants("/rosout")
    assert not sel.wants("/_hidden/x")
    sel = TopicSelection(["imu/front"], regex=r"/ir/.*", exclude_topics=["/ir/front_3"])
    assert sel.wants("/imu/front") and sel.wants("/ir/front_0") and not sel.wants("/ir/front_3")
    assert not sel.wants("/joint_states")
    assert TopicSelection(["/rosout"]).wants("/rosout")
    assert parse_remaps(["a:=/b/c"]) == {"/a": "/b/c"}
    with pytest.raises(ValueError):
        parse_remaps(["nope"])
