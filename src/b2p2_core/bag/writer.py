"""A rosbag2-compatible bag writer with MCAP storage, ROS-free.

The bag is a directory ``<name>/`` holding ``<name>_0.mcap``, ``<name>_1.mcap``, ... and
``metadata.yaml``. Each MCAP file has the ``ros2`` profile, one ``ros2msg`` schema per type
(the .msg text with its dependencies), one ``cdr`` channel per topic whose metadata holds
``offered_qos_profiles`` and ``topic_type_hash``, zstd-compressed chunks, and at close the
``rosbag2`` metadata record and a summary (chunk indexes, statistics).

Crash safety: every completed chunk goes straight to the kernel (no user-space buffer),
and a chunk is closed at least every ``chunk_interval`` seconds of wall time, so a process
killed by SIGKILL leaves a file readable up to its last completed chunk (see repair.py).

Times are integer nanoseconds (``log_time``: reception, ``publish_time``: publication), in
whatever clock the caller records (system time, or simulation time).
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from . import metadata as meta
from . import qos as qos_mod
from .msgdefs import message_definition

LIBRARY = "b2p2_core.bag"


class _DirectFile:
    """Unbuffered binary sink: each write reaches the kernel at once (SIGKILL-safe)."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0

    def write(self, data: bytes | memoryview) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def fsync(self) -> None:
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass
class TopicSpec:
    """A topic to record: its type and what its publishers offered."""

    name: str
    type: str  # pkg/msg/Type
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    serialization_format: str = "cdr"
    schema_text: str | None = None  # None: built from the installed .msg files
    type_hash: str | None = None  # None: from the installed type description JSON


class BagWriter:
    """Write serialized messages into a rosbag2 MCAP bag directory.

    ``max_file_size`` (bytes) and ``max_file_duration`` (s) split the bag into several files
    (0: no limit); :meth:`split` splits on demand. Not thread-safe: one writer thread.
    """

    def __init__(self, path: str | os.PathLike[str], compression: str = "zstd", chunk_size: int = 1 << 20,
                 chunk_interval: float = 1.0, max_file_size: int = 0, max_file_duration: float = 0.0,
                 custom_data: Mapping[str, str] | None = None, overwrite: bool = False) -> None:
        self.path = Path(path)
        if self.path.exists() and any(self.path.iterdir()) and not overwrite:
            raise FileExistsError(f"bag directory {self.path} exists and is not empty")
        self.path.mkdir(parents=True, exist_ok=True)
        if overwrite:
            for f in self.path.glob("*.mcap"):
                f.unlink()
        if compression not in ("zstd", "none", ""):
            raise ValueError(f"compression must be 'zstd' or 'none', not {compression!r}")
        self.compression = CompressionType.ZSTD if compression == "zstd" else CompressionType.NONE
        self.chunk_size = int(chunk_size)
        self.chunk_interval = float(chunk_interval)
        self.max_file_size = int(max_file_size)
        self.max_file_duration_ns = int(max_file_duration * 1e9)
        self.custom_data: dict[str, str] = dict(custom_data or {})
        self.topics: dict[str, meta.TopicMeta] = {}
        self._specs: dict[str, TopicSpec] = {}
        self._texts: dict[str, tuple[str, str]] = {}  # type -> (schema text, hash)
        self.files: list[meta.FileMeta] = []
        self._closed_bytes = 0
        self._writer: Writer | None = None
        self._sink: _DirectFile | None = None
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._file_end_ns = 0
        self._last_chunk = time.monotonic()
        self._dirty = False
        self._open_file()

    # -- files -------------------------------------------------------------------------------
    @property
    def current_file(self) -> Path:
        return self.path / self.files[-1].path

    @property
    def bytes_written(self) -> int:
        """Bytes on disk over all files of the bag (the open file's pending chunk excluded)."""
        return self._closed_bytes + (self._sink.tell() if self._sink else 0)

    def _open_file(self) -> None:
        name = f"{self.path.name}_{len(self.files)}.mcap"
        self._sink = _DirectFile(self.path / name)
        self._writer = Writer(self._sink, chunk_size=self.chunk_size, compression=self.compression)  # type: ignore[arg-type]
        self._writer.start(profile="ros2", library=LIBRARY)
        self.files.append(meta.FileMeta(name))
        self._channels = {}
        self._schemas = {}
        self._file_end_ns = 0
        for spec in self._specs.values():
            self._register(spec)

    def _close_file(self) -> None:
        assert self._writer is not None and self._sink is not None
        self._writer.add_metadata("rosbag2", {
            "serialized_metadata": meta.dump(self.document()),
            "ROS_DISTRO": os.environ.get("ROS_DISTRO") or meta.ROS_DISTRO_DEFAULT,
        })
        self._writer.finish()
        self._closed_bytes += self._sink.tell()
        self._sink.close()
        self._writer = None
        self._sink = None

    def split(self) -> Path:
        """Close the current file and continue in a new one; returns the new file."""
        self._close_file()
        self._open_file()
        self.write_metadata()
        return self.current_file

    # -- topics ------------------------------------------------------------------------------
    def add_topic(self, spec: TopicSpec) -> None:
        """Declare a topic (before its first message). Re-declaring updates its QoS."""
        if spec.name in self._specs:
            self._specs[spec.name].offered_qos_profiles = list(spec.offered_qos_profiles)
            self.topics[spec.name].offered_qos_profiles = list(spec.offered_qos_profiles)
            return
        if spec.type not in self._texts:
            if spec.schema_text is None or spec.type_hash is None:
                d = message_definition(spec.type)
                text = spec.schema_text if spec.schema_text is not None else d.text
                hsh = spec.type_hash if spec.type_hash is not None else d.type_hash
            else:
                text, hsh = spec.schema_text, spec.type_hash
            self._texts[spec.type] = (text, hsh)
        self._specs[spec.name] = spec
        self.topics[spec.name] = meta.TopicMeta(spec.name, spec.type, spec.serialization_format,
                                                list(spec.offered_qos_profiles), self._texts[spec.type][1])
        self._register(spec)

    def _register(self, spec: TopicSpec) -> None:
        assert self._writer is not None
        text, hsh = self._texts[spec.type]
        if spec.type not in self._schemas:
            self._schemas[spec.type] = self._writer.register_schema(spec.type, "ros2msg", text.encode("utf-8"))
        self._channels[spec.name] = self._writer.register_channel(
            spec.name, spec.serialization_format, self._schemas[spec.type],
            {"offered_qos_profiles": qos_mod.dump_profiles(spec.offered_qos_profiles), "topic_type_hash": hsh})

    # -- messages ----------------------------------------------------------------------------
    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None,
              sequence: int = 0) -> None:
        """Write one serialized message of a declared topic."""
        assert self._writer is not None and self._sink is not None
        f = self.files[-1]
        if self.max_file_duration_ns and f.message_count and log_time - f.starting_time_ns >= self.max_file_duration_ns:
            self.split()
            f = self.files[-1]
        elif self.max_file_size and f.message_count and self._sink.tell() >= self.max_file_size:
            self.split()
            f = self.files[-1]
        channel = self._channels.get(topic)
        if channel is None:
            raise KeyError(f"topic {topic!r} was not declared with add_topic")
        self._writer.add_message(channel, int(log_time), data, int(publish_time if publish_time is not None else log_time),
                                 sequence & 0xFFFFFFFF)
        if f.message_count == 0 or log_time < f.starting_time_ns:
            end = max(self._file_end_ns, f.starting_time_ns + f.duration_ns) if f.message_count else log_time
            f.starting_time_ns = int(log_time)
            self._file_end_ns = max(end, log_time)
        self._file_end_ns = max(self._file_end_ns, int(log_time))
        f.duration_ns = self._file_end_ns - f.starting_time_ns
        f.message_count += 1
        self.topics[topic].message_count += 1
        self._dirty = True
        self.tick()

    def tick(self) -> None:
        """Close the open chunk if it is older than ``chunk_interval`` (call when idle too)."""
        if self._dirty and self._writer is not None and time.monotonic() - self._last_chunk >= self.chunk_interval:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk now: everything written so far survives a SIGKILL."""
        if self._writer is not None:
            self._writer.flush()
        self._last_chunk = time.monotonic()
        self._dirty = False

    # -- metadata ----------------------------------------------------------------------------
    def document(self) -> dict[str, Any]:
        return meta.bag_document(list(self.topics.values()), self.files, self.custom_data,
                                 compression_format="", compression_mode="")

    def write_metadata(self) -> Path:
        return meta.write_metadata_yaml(self.path, self.document())

    def close(self) -> None:
        """Finish the open file (summary, indexes) and write metadata.yaml."""
        if self._writer is None:
            return
        self._close_file()
        self.write_metadata()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
