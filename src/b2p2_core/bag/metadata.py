"""rosbag2 bag metadata (``metadata.yaml``, version 9), ROS-free.

The same document is stored in each MCAP file as the metadata record ``rosbag2``
(key ``serialized_metadata``), which is how rosbag2's MCAP plugin does it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from . import qos as qos_mod

VERSION = 9
ROS_DISTRO_DEFAULT = "jazzy"


@dataclass
class TopicMeta:
    """One topic of a bag."""

    name: str
    type: str  # pkg/msg/Type
    serialization_format: str = "cdr"
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0


@dataclass
class FileMeta:
    """One storage file of a bag (relative path inside the bag directory)."""

    path: str
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0


def bag_document(topics: list[TopicMeta], files: list[FileMeta], custom_data: Mapping[str, str] | None = None,
                 ros_distro: str | None = None, compression_format: str = "",
                 compression_mode: str = "") -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping."""
    with_msgs = [f for f in files if f.message_count]
    start = min((f.starting_time_ns for f in with_msgs), default=0)
    end = max((f.starting_time_ns + f.duration_ns for f in with_msgs), default=start)
    return {
        "version": VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": int(end - start)},
        "starting_time": {"nanoseconds_since_epoch": int(start)},
        "message_count": int(sum(f.message_count for f in files)),
        "topics_with_message_count": [
            {"topic_metadata": {
                "name": t.name,
                "type": t.type,
                "serialization_format": t.serialization_format,
                "offered_qos_profiles": [qos_mod.normalise(p) for p in t.offered_qos_profiles],
                "type_description_hash": t.type_description_hash,
            }, "message_count": int(t.message_count)} for t in topics],
        "compression_format": compression_format,
        "compression_mode": compression_mode,
        "relative_file_paths": [f.path for f in files],
        "files": [{"path": f.path, "starting_time": {"nanoseconds_since_epoch": int(f.starting_time_ns)},
                   "duration": {"nanoseconds": int(f.duration_ns)}, "message_count": int(f.message_count)}
                  for f in files],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ros_distro or os.environ.get("ROS_DISTRO") or ROS_DISTRO_DEFAULT,
    }


def dump(document: Mapping[str, Any]) -> str:
    """YAML text of the bag document (without the top-level key)."""
    return yaml.safe_dump(dict(document), sort_keys=False, default_flow_style=False)


def write_metadata_yaml(bag_dir: Path, document: Mapping[str, Any]) -> Path:
    """Write ``metadata.yaml`` atomically (temporary file, then rename)."""
    path = Path(bag_dir) / "metadata.yaml"
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": dict(document)}, sort_keys=False,
                                  default_flow_style=False), encoding="utf-8")
    os.replace(tmp, path)
    return path


def read_metadata_yaml(bag_dir: Path) -> dict[str, Any] | None:
    """The ``rosbag2_bagfile_information`` mapping, or None if absent or unreadable."""
    path = Path(bag_dir) / "metadata.yaml"
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return None
    if not isinstance(data, dict) or not isinstance(data.get("rosbag2_bagfile_information"), dict):
        return None
    return data["rosbag2_bagfile_information"]
