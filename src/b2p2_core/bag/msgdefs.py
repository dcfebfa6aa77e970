"""Message definitions for MCAP schemas (ros2msg) and type hashes (RIHS01), ROS-free.

rosbag2 stores, for each topic type, the text of its ``.msg`` file followed by the text of
every message type it depends on, each introduced by a line of 80 ``=`` and a line
``MSG: pkg/Type`` (the ``ros2msg`` schema encoding of the MCAP ``ros2`` profile). The
definitions are read from the installed interface packages: ``share/<pkg>/msg/<Type>.msg``
under every prefix of ``AMENT_PREFIX_PATH``; the type hash from the type description JSON
next to it (``share/<pkg>/msg/<Type>.json``, written by rosidl since Iron).
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring", "time", "duration",
})


class DefinitionNotFound(LookupError):
    """A message type whose .msg file is not in any prefix of AMENT_PREFIX_PATH."""


@dataclass(frozen=True)
class MessageDefinition:
    """Everything a bag needs to describe one message type."""

    type_name: str  # "pkg/msg/Type"
    text: str  # the concatenated ros2msg schema text (UTF-8)
    type_hash: str  # "RIHS01_<64 hex>", or "" when no type description JSON is installed
    dependencies: tuple[str, ...]  # "pkg/Type" of every nested type, in schema order


def normalise_type(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` → (pkg, Type)."""
    parts = type_name.strip().split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"not a message type name: {type_name!r}")


def _prefixes() -> list[Path]:
    return [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]


@cache
def _find_file(pkg: str, name: str, ext: str, prefixes: tuple[str, ...]) -> Path | None:
    for prefix in prefixes:
        candidate = Path(prefix) / "share" / pkg / "msg" / f"{name}.{ext}"
        if candidate.is_file():
            return candidate
    return None


def msg_file(pkg: str, name: str) -> Path:
    """Path of the installed ``<pkg>/msg/<name>.msg``."""
    found = _find_file(pkg, name, "msg", tuple(str(p) for p in _prefixes()))
    if found is None:
        raise DefinitionNotFound(f"{pkg}/msg/{name}.msg not found under AMENT_PREFIX_PATH")
    return found


_FIELD = re.compile(r"^\s*([A-Za-z][A-Za-z0-9_/]*)(?:\[[^\]]*\]|<=\d+)*\s+[A-Za-z]")


def field_types(text: str, pkg: str) -> list[str]:
    """Non-primitive field types of a .msg text as ``pkg/Type``, in order of appearance."""
    out: list[str] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        m = _FIELD.match(line)
        if not m:
            continue
        base = m.group(1)
        if "=" in line.split(None, 1)[1].split("#")[0] and base in PRIMITIVES:
            continue  # constant
        base = re.sub(r"<=\d+$", "", base)
        if base in PRIMITIVES:
            continue
        if "/" in base:
            p, n = normalise_type(base)
        else:
            p, n = pkg, base
        out.append(f"{p}/{n}")
    return out


def type_hash(pkg: str, name: str) -> str:
    """RIHS01 hash from the installed type description JSON, "" if there is none."""
    found = _find_file(pkg, name, "json", tuple(str(p) for p in _prefixes()))
    if found is None:
        return ""
    try:
        data = json.loads(found.read_text(encoding="utf-8"))
        for entry in data.get("type_hashes", []):
            if entry.get("type_name") == f"{pkg}/msg/{name}":
                return str(entry.get("hash_string", ""))
    except (OSError, ValueError):
        return ""
    return ""


@cache
def message_definition(type_name: str) -> MessageDefinition:
    """The ros2msg schema text of ``type_name`` with all its dependencies, and its hash."""
    pkg, name = normalise_type(type_name)
    top = msg_file(pkg, name).read_text(encoding="utf-8")
    seen: list[str] = []
    texts: dict[str, str] = {}
    stack = list(reversed(field_types(top, pkg)))
    # depth-first, in order of first use (what rosbag2's local definition source does)
    while stack:
        dep = stack.pop()
        if dep in texts:
            continue
        dpkg, dname = normalise_type(dep)
        text = msg_file(dpkg, dname).read_text(encoding="utf-8")
        texts[dep] = text
        seen.append(dep)
        stack.extend(reversed([d for d in field_types(text, dpkg) if d not in texts]))
    parts = [top.rstrip("\n")]
    for dep in seen:
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{texts[dep].rstrip(chr(10))}")
    return MessageDefinition(f"{pkg}/msg/{name}", "\n".join(parts) + "\n", type_hash(pkg, name),
                             tuple(seen))
