"""Read rosbag2 MCAP bags (a bag directory, or one .mcap file), ROS-free.

Complete files are read through their summary (chunk indexes, in log-time order). A file
without a summary (a recorder killed by SIGKILL) is read as a stream up to its last
complete record: everything in completed chunks comes back, the torn tail is ignored.
"""

from __future__ import annotations

import heapq
import struct
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2._dynamic import generate_dynamic

from . import metadata as meta
from . import qos as qos_mod


@dataclass
class TopicInfo:
    name: str
    type: str
    message_count: int = 0
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_hash: str = ""
    schema_text: str = ""
    serialization_format: str = "cdr"


class RawMessage(NamedTuple):
    """One serialized message of a bag."""

    topic: str
    type: str
    log_time: int  # ns
    publish_time: int  # ns
    sequence: int
    data: bytes


@dataclass
class FileScan:
    """What a stream read of one file found."""

    path: Path
    complete: bool  # summary and footer present
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    message_count: int = 0
    valid_bytes: int = 0  # offset just after the last complete record
    error: str = ""


def bag_files(path: str | Path) -> list[Path]:
    """MCAP files of a bag directory in order (metadata.yaml order, else by split index)."""
    p = Path(path)
    if p.is_file():
        return [p]
    if not p.is_dir():
        raise FileNotFoundError(f"no bag at {p}")
    doc = meta.read_metadata_yaml(p)
    if doc:
        files = [p / Path(rel).name for rel in doc.get("relative_file_paths", [])]
        if files and all(f.exists() for f in files):
            extra = sorted(set(p.glob("*.mcap")) - set(files), key=_split_index)
            return files + extra
    return sorted(p.glob("*.mcap"), key=_split_index)


def _split_index(f: Path) -> tuple[int, str]:
    stem = f.stem
    tail = stem.rsplit("_", 1)[-1]
    return (int(tail) if tail.isdigit() else 1 << 30, f.name)


def is_complete(path: Path) -> bool:
    """True when the file ends with a footer and the closing magic."""
    try:
        with open(path, "rb") as f:
            f.seek(0, 2)
            size = f.tell()
            if size < 8 + 8 + 29:
                return False
            f.seek(size - 8)
            if f.read(8) != b"\x89MCAP0\r\n":
                return False
            f.seek(0)
            return make_reader(f).get_summary() is not None
    except (OSError, McapError, ValueError, EOFError):
        return False


def scan_stream(path: Path, on_message: Callable[[Channel, Schema | None, Message], None] | None = None) -> FileScan:
    """Read a file record by record, stopping quietly at the first torn or corrupt record."""
    scan = FileScan(path, complete=False)
    with open(path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, emit_chunks=True, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)
                    for r in inner:
                        _take(scan, r, on_message)
                else:
                    _take(scan, record, on_message)
                scan.valid_bytes = f.tell()
                if type(record).__name__ == "Footer":
                    scan.complete = True
        except Exception as exc:  # noqa: BLE001 - the torn tail raises anything from EOF to CRC
            scan.error = f"{type(exc).__name__}: {exc}"
    return scan


def _take(scan: FileScan, r: Any, on_message: Callable[..., None] | None) -> None:
    if isinstance(r, Schema):
        scan.schemas[r.id] = r
    elif isinstance(r, Channel):
        scan.channels[r.id] = r
    elif isinstance(r, Message):
        scan.message_count += 1
        if on_message is not None:
            ch = scan.channels.get(r.channel_id)
            if ch is not None:
                on_message(ch, scan.schemas.get(ch.schema_id), r)
    elif isinstance(r, Metadata):
        scan.metadata.append(r)


class BagReader:
    """Topics, metadata and messages of a bag directory or a single .mcap file."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.files = bag_files(self.path)
        if not self.files:
            raise FileNotFoundError(f"no .mcap file in {self.path}")
        self.document = meta.read_metadata_yaml(self.path) if self.path.is_dir() else None
        self.complete = {f: is_complete(f) for f in self.files}
        self.topics: dict[str, TopicInfo] = {}
        self.start_ns = 0
        self.end_ns = 0
        self.message_count = 0
        self.rosbag2_metadata: dict[str, str] = {}
        self.library = ""
        self.profile = ""
        self._index()

    def _index(self) -> None:
        starts, ends = [], []
        for f in self.files:
            if self.complete[f]:
                with open(f, "rb") as fh:
                    reader = make_reader(fh)
                    header = reader.get_header()
                    self.profile, self.library = header.profile, header.library
                    summary = reader.get_summary()
                    assert summary is not None
                    counts = summary.statistics.channel_message_counts if summary.statistics else {}
                    for cid, ch in summary.channels.items():
                        self._add_channel(ch, summary.schemas.get(ch.schema_id), counts.get(cid, 0))
                    if summary.statistics and summary.statistics.message_count:
                        starts.append(summary.statistics.message_start_time)
                        ends.append(summary.statistics.message_end_time)
                        self.message_count += summary.statistics.message_count
                    for m in reader.iter_metadata():
                        if m.name == "rosbag2":
                            self.rosbag2_metadata = dict(m.metadata)
            else:
                times: list[int] = []
                counts2: dict[int, int] = {}

                def on_msg(ch: Channel, _s: Schema | None, m: Message,
                           times: list[int] = times, counts2: dict[int, int] = counts2) -> None:
                    times.append(m.log_time)
                    counts2[ch.id] = counts2.get(ch.id, 0) + 1

                scan = scan_stream(f, on_msg)
                for cid, ch in scan.channels.items():
                    self._add_channel(ch, scan.schemas.get(ch.schema_id), counts2.get(cid, 0))
                if times:
                    starts.append(min(times))
                    ends.append(max(times))
                    self.message_count += len(times)
        self.start_ns = min(starts, default=0)
        self.end_ns = max(ends, default=0)

    def _add_channel(self, ch: Channel, schema: Schema | None, count: int) -> None:
        t = self.topics.get(ch.topic)
        if t is None:
            t = TopicInfo(ch.topic, schema.name if schema else "", 0,
                          qos_mod.parse_profiles(ch.metadata.get("offered_qos_profiles", "")),
                          ch.metadata.get("topic_type_hash", ""),
                          schema.data.decode("utf-8", "replace") if schema else "", ch.message_encoding)
            self.topics[ch.topic] = t
        t.message_count += count

    @property
    def duration_ns(self) -> int:
        return self.end_ns - self.start_ns

    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[RawMessage]:
        """Messages in log-time order (per file; files follow each other), optionally filtered."""
        wanted = set(topics) if topics is not None else None
        its = [self._file_messages(f, wanted, start_ns, end_ns) for f in self.files]
        yield from heapq.merge(*its, key=lambda m: m.log_time)

    def _file_messages(self, f: Path, wanted: set[str] | None, start_ns: int | None,
                       end_ns: int | None) -> Iterator[RawMessage]:
        if self.complete[f]:
            yield from _indexed_messages(f, wanted, start_ns, end_ns)
        else:
            out: list[RawMessage] = []

            def on_msg(ch: Channel, s: Schema | None, m: Message) -> None:
                if wanted is not None and ch.topic not in wanted:
                    return
                if (start_ns is not None and m.log_time < start_ns) or (end_ns is not None and m.log_time > end_ns):
                    return
                out.append(RawMessage(ch.topic, s.name if s else "", m.log_time, m.publish_time, m.sequence, m.data))

            scan_stream(f, on_msg)
            out.sort(key=lambda m: m.log_time)
            yield from out


_MSG_HEAD = struct.Struct("<HIQQ")
_REC_HEAD = struct.Struct("<BQ")
_CHUNK_HEAD = struct.Struct("<QQQI")


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":  # the decompressors are imported by the bags that need them (lz4 is optional)
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise McapError(f"unsupported chunk compression {compression!r}")


def _indexed_messages(f: Path, wanted: set[str] | None, start_ns: int | None,
                      end_ns: int | None) -> Iterator[RawMessage]:
    """Messages of a complete file in log-time order, chunk by chunk.

    Chunks are visited in the order of their start times; chunks whose time ranges
    overlap are read together and their messages sorted, so the order is exact. Message
    records are cut out of the decompressed chunks with struct (much faster than the
    generic record parser of the mcap package, which also orders through a heap).
    """
    with open(f, "rb") as fh:
        summary = make_reader(fh).get_summary()
        assert summary is not None
        channels = summary.channels
        names = {cid: (ch.topic, summary.schemas[ch.schema_id].name if ch.schema_id in summary.schemas else "")
                 for cid, ch in channels.items()}
        keep = {cid for cid, (topic, _t) in names.items() if wanted is None or topic in wanted}
        lo = start_ns if start_ns is not None else 0
        hi = end_ns if end_ns is not None else (1 << 64) - 1
        chunks = sorted((ci for ci in summary.chunk_indexes if ci.message_end_time >= lo and ci.message_start_time <= hi
                         and (wanted is None or not ci.message_index_offsets
                              or keep.intersection(ci.message_index_offsets))),
                        key=lambda ci: (ci.message_start_time, ci.chunk_start_offset))
        group: list[Any] = []
        group_end = -1
        for ci in chunks + [None]:
            if ci is not None and (not group or ci.message_start_time <= group_end):
                group.append(ci)
                group_end = max(group_end, ci.message_end_time)
                continue
            out: list[tuple[int, int, int, int, int, int, bytes]] = []
            for g in group:
                fh.seek(g.chunk_start_offset)
                head = fh.read(9)
                _op, length = _REC_HEAD.unpack(head)
                rec = fh.read(length)
                _s, _e, usize, _crc = _CHUNK_HEAD.unpack_from(rec, 0)
                (clen,) = struct.unpack_from("<I", rec, 28)
                comp = rec[32:32 + clen].decode()
                pos = 32 + clen
                (dlen,) = struct.unpack_from("<Q", rec, pos)
                data = _decompress(comp, rec[pos + 8:pos + 8 + dlen], usize)
                p, n = 0, len(data)
                unpack_rec, unpack_msg = _REC_HEAD.unpack_from, _MSG_HEAD.unpack_from
                while p + 9 <= n:
                    op, ln = unpack_rec(data, p)
                    if op == 0x05:
                        cid, seq, lt, pt = unpack_msg(data, p + 9)
                        if cid in keep and lo <= lt <= hi:
                            out.append((lt, g.chunk_start_offset, p, cid, seq, pt, data[p + 31:p + 9 + ln]))
                    p += 9 + ln
            if len(group) > 1 or any(out[i][0] > out[i + 1][0] for i in range(len(out) - 1)):
                out.sort(key=lambda x: (x[0], x[1], x[2]))
            for lt, _o, _p, cid, seq, pt, payload in out:
                topic, type_name = names[cid]
                yield RawMessage(topic, type_name, lt, pt, seq, payload)
            group = [ci] if ci is not None else []
            group_end = ci.message_end_time if ci is not None else -1


class Decoder:
    """CDR → Python objects for any topic of a bag, from the schemas it carries."""

    def __init__(self, reader: BagReader) -> None:
        self._gen = generate_dynamic
        self._types = {t.name: t for t in reader.topics.values()}
        self._cache: dict[str, Callable[[bytes], Any]] = {}

    def decoder(self, type_name: str, schema_text: str) -> Callable[[bytes], Any]:
        fn = self._cache.get(type_name)
        if fn is None:
            fn = self._gen(type_name, schema_text)[type_name]
            self._cache[type_name] = fn
        return fn

    def decode(self, msg: RawMessage) -> Any:
        t = self._types[msg.topic]
        return self.decoder(t.type, t.schema_text)(msg.data)
