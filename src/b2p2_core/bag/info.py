"""``bag info``: what ``ros2 bag info`` shows, as a dict and as text. ROS-free."""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path
from typing import Any

from . import qos as qos_mod
from .reader import BagReader


def _stamp(ns: int) -> str:
    t = _dt.datetime.fromtimestamp(ns / 1e9, tz=_dt.UTC)
    return f"{t.strftime('%b %d %Y %H:%M:%S')}.{int(ns % 1_000_000_000) // 1_000_000:03d} ({ns / 1e9:.9f})"


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024  # type: ignore[assignment]
    return str(n)


def bag_info(path: str | Path) -> dict[str, Any]:
    """Files, size, storage, distro, duration, start/end, counts and topics of a bag."""
    r = BagReader(path)
    doc = r.document or {}
    topics = []
    for t in sorted(r.topics.values(), key=lambda t: t.name):
        topics.append({
            "name": t.name, "type": t.type, "count": t.message_count, "serialization_format": t.serialization_format,
            "type_hash": t.type_hash, "latched": qos_mod.is_latched(t.offered_qos_profiles),
            "reliability": sorted({p["reliability"] for p in t.offered_qos_profiles}),
            "durability": sorted({p["durability"] for p in t.offered_qos_profiles}),
            "publishers": len(t.offered_qos_profiles),
            "rate_hz": (t.message_count - 1) / (r.duration_ns / 1e9) if r.duration_ns > 0 and t.message_count > 1 else 0.0,
        })
    return {
        "path": str(r.path),
        "files": [f.name for f in r.files],
        "complete_files": [f.name for f in r.files if r.complete[f]],
        "torn_files": [f.name for f in r.files if not r.complete[f]],
        "size_bytes": sum(f.stat().st_size for f in r.files),
        "storage_identifier": "mcap",
        "profile": r.profile,
        "library": r.library,
        "ros_distro": doc.get("ros_distro", r.rosbag2_metadata.get("ROS_DISTRO", "")),
        "metadata_yaml": r.document is not None,
        "duration_s": r.duration_ns / 1e9,
        "start_ns": r.start_ns,
        "end_ns": r.end_ns,
        "message_count": r.message_count,
        "topics": topics,
        "custom_data": doc.get("custom_data") or {},
    }


def format_info(info: dict[str, Any]) -> str:
    """Text in the layout of ``ros2 bag info``."""
    lines = [
        f"Files:             {info['files'][0] if info['files'] else ''}",
        *[f"                   {f}" for f in info["files"][1:]],
        f"Bag size:          {_size(info['size_bytes'])}",
        f"Storage id:        {info['storage_identifier']}",
        f"ROS Distro:        {info['ros_distro']}",
        f"Duration:          {info['duration_s']:.9f}s",
        f"Start:             {_stamp(info['start_ns'])}",
        f"End:               {_stamp(info['end_ns'])}",
        f"Messages:          {info['message_count']}",
    ]
    if info["torn_files"]:
        lines.append(f"Torn files:        {', '.join(info['torn_files'])} (run `bag repair`)")
    width = max((len(t["name"]) for t in info["topics"]), default=0)
    twidth = max((len(t["type"]) for t in info["topics"]), default=0)
    for i, t in enumerate(info["topics"]):
        head = "Topic information: " if i == 0 else "                   "
        extra = " | latched" if t["latched"] else ""
        lines.append(f"{head}Topic: {t['name']:<{width}} | Type: {t['type']:<{twidth}} | Count: {t['count']} | "
                     f"Serialization Format: {t['serialization_format']}{extra}")
    if not info["topics"]:
        lines.append("Topic information: ")
    lost = info["custom_data"].get("b2p2.recorder.lost_messages")
    if lost:
        lines.append(f"Lost messages:     {json.loads(lost)}")
    return "\n".join(lines)
