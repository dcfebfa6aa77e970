"""Rebuild a complete bag from MCAP files left torn by a killed recorder, ROS-free.

A recorder killed by SIGKILL leaves its last file without summary, footer or metadata
record, and the bag without an up-to-date metadata.yaml. ``repair_bag`` reads each torn
file as a stream up to its last complete chunk, rewrites it as a complete MCAP file
(same schemas, channels, messages; summary; the ``rosbag2`` metadata record), keeps the
original beside it as ``<file>.torn`` (unless ``keep_original=False``) and rewrites
metadata.yaml from what the files really hold.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Channel, Message, Schema
from mcap.writer import CompressionType, Writer

from . import metadata as meta
from . import qos as qos_mod
from .reader import BagReader, bag_files, is_complete, scan_stream
from .writer import LIBRARY, _DirectFile


@dataclass
class FileRepair:
    path: str
    was_complete: bool
    messages_recovered: int = 0
    bytes_before: int = 0
    bytes_dropped: int = 0  # torn tail that could not be read
    error: str = ""


@dataclass
class RepairReport:
    bag: str
    files: list[FileRepair] = field(default_factory=list)
    message_count: int = 0
    metadata_rewritten: bool = False

    @property
    def repaired(self) -> bool:
        return any(not f.was_complete for f in self.files)


def repair_file(path: Path, keep_original: bool = True) -> FileRepair:
    """Rewrite one torn MCAP file as a complete one (no-op for a complete file)."""
    rep = FileRepair(path.name, is_complete(path), bytes_before=path.stat().st_size)
    if rep.was_complete:
        return rep
    tmp = path.with_name(path.name + ".repairing")
    sink = _DirectFile(tmp)
    writer = Writer(sink, compression=CompressionType.ZSTD)  # type: ignore[arg-type]
    writer.start(profile="ros2", library=LIBRARY + " (repaired)")
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    counts: dict[int, int] = {}
    times = [2**63, 0]

    def _register(ch: Channel, schema: Schema | None) -> None:
        """Declare a channel of the torn file (and its schema, once) in the new file."""
        sid = 0
        if schema is not None:
            if schema.id not in schema_ids:
                schema_ids[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            sid = schema_ids[schema.id]
        channel_ids[ch.id] = writer.register_channel(ch.topic, ch.message_encoding, sid, dict(ch.metadata))

    def on_msg(ch: Channel, schema: Schema | None, m: Message) -> None:
        if ch.id not in channel_ids:
            _register(ch, schema)
        writer.add_message(channel_ids[ch.id], m.log_time, m.data, m.publish_time, m.sequence)
        rep.messages_recovered += 1
        counts[ch.id] = counts.get(ch.id, 0) + 1
        times[0] = min(times[0], m.log_time)
        times[1] = max(times[1], m.log_time)

    scan = scan_stream(path, on_msg)
    # channels declared in the torn file but without any surviving message are kept too
    for ch in scan.channels.values():
        if ch.id not in channel_ids:
            _register(ch, scan.schemas.get(ch.schema_id))
    rep.error = scan.error
    rep.bytes_dropped = rep.bytes_before - scan.valid_bytes
    topics = []
    for ch in scan.channels.values():
        schema = scan.schemas.get(ch.schema_id)
        topics.append(meta.TopicMeta(ch.topic, schema.name if schema else "", ch.message_encoding,
                                     qos_mod.parse_profiles(ch.metadata.get("offered_qos_profiles", "")),
                                     ch.metadata.get("topic_type_hash", ""), counts.get(ch.id, 0)))
    fm = meta.FileMeta(path.name, times[0] if rep.messages_recovered else 0,
                       times[1] - times[0] if rep.messages_recovered else 0, rep.messages_recovered)
    doc = meta.bag_document(topics, [fm])
    writer.add_metadata("rosbag2", {"serialized_metadata": meta.dump(doc), "ROS_DISTRO": os.environ.get("ROS_DISTRO") or "jazzy"})
    writer.finish()
    sink.close()
    if keep_original:
        os.replace(path, path.with_name(path.name + ".torn"))
    os.replace(tmp, path)
    return rep


def rebuild_metadata(bag_dir: Path) -> dict:
    """metadata.yaml from the files themselves (keeps custom_data of an older one)."""
    old = meta.read_metadata_yaml(bag_dir) or {}
    reader = BagReader(bag_dir)
    topics = [meta.TopicMeta(t.name, t.type, t.serialization_format, qos_mod.parse_profiles(t.offered_qos_profiles),
                             t.type_hash, t.message_count) for t in reader.topics.values()]
    files = []
    for f in reader.files:
        single = BagReader(f)
        files.append(meta.FileMeta(f.name, single.start_ns, single.duration_ns, single.message_count))
    custom = dict(old.get("custom_data") or {})
    doc = meta.bag_document(topics, files, custom or None, ros_distro=old.get("ros_distro"))
    meta.write_metadata_yaml(bag_dir, doc)
    return doc


def repair_bag(path: str | os.PathLike[str], keep_original: bool = True) -> RepairReport:
    """Repair every torn file of a bag directory (or the directory of one .mcap file)."""
    p = Path(path)
    bag_dir = p if p.is_dir() else p.parent
    report = RepairReport(str(bag_dir))
    files = [p] if p.is_file() else bag_files(bag_dir)
    for f in files:
        report.files.append(repair_file(f, keep_original))
    doc = rebuild_metadata(bag_dir)
    report.metadata_rewritten = True
    report.message_count = int(doc["message_count"])
    return report
