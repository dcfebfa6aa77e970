"""Deterministic, non-default values for any ROS 2 message (by rosidl introspection).

Used by the interface round-trip test: both processes fill a message from the same
seed and compare. Floats are finite (NaN would break equality), strings printable.
"""

from __future__ import annotations

import array
import importlib
import random
from typing import Any

from rosidl_parser import definition as d

_INT_RANGES = {
    "int8": (-128, 127), "uint8": (0, 255), "int16": (-2**15, 2**15 - 1), "uint16": (0, 2**16 - 1),
    "int32": (-2**31, 2**31 - 1), "uint32": (0, 2**32 - 1), "int64": (-2**63, 2**63 - 1),
    "uint64": (0, 2**64 - 1), "char": (0, 127), "byte": (0, 255), "octet": (0, 255),
}


def _basic(t: d.BasicType, rng: random.Random) -> Any:
    name = t.typename
    if name in ("float", "double", "long double", "float32", "float64"):
        v = rng.uniform(-1e3, 1e3)
        return float(array.array("f", [v])[0]) if name in ("float", "float32") else v
    if name == "boolean":
        return rng.random() < 0.5
    if name in ("octet", "byte"):
        return bytes([rng.randint(0, 255)])
    if name == "char":
        return chr(rng.randint(33, 126))
    lo, hi = _INT_RANGES[name]
    return rng.randint(lo, hi)


def _class_of(t: d.NamespacedType) -> type:
    module = importlib.import_module(".".join(t.namespaces))
    return getattr(module, t.name)


def _value(t: Any, rng: random.Random) -> Any:
    if isinstance(t, d.BasicType):
        return _basic(t, rng)
    if isinstance(t, (d.UnboundedString, d.BoundedString, d.UnboundedWString, d.BoundedWString)):
        n = rng.randint(1, 12)
        if isinstance(t, (d.BoundedString, d.BoundedWString)):
            n = min(n, t.maximum_size)
        return "".join(chr(rng.randint(97, 122)) for _ in range(n))
    if isinstance(t, d.NamespacedType):
        return fill(_class_of(t), rng)
    if isinstance(t, d.Array):
        return [_value(t.value_type, rng) for _ in range(t.size)]
    if isinstance(t, (d.UnboundedSequence, d.BoundedSequence)):
        n = rng.randint(1, 3)
        if isinstance(t, d.BoundedSequence):
            n = min(n, t.maximum_size)
        return [_value(t.value_type, rng) for _ in range(n)]
    raise TypeError(f"unsupported field type {t!r}")


def fill(cls: type, rng: random.Random | int) -> Any:
    """An instance of ``cls`` with every field set from ``rng`` (or a seed)."""
    if not isinstance(rng, random.Random):
        rng = random.Random(rng)
    msg = cls()
    for name, t in zip(msg.get_fields_and_field_types().keys(), cls.SLOT_TYPES):
        setattr(msg, name, _value(t, rng))
    return msg


def interface_classes(package: str) -> tuple[list[type], list[type]]:
    """(message classes, service classes) of an installed interface package."""
    from pathlib import Path

    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory(package))
    msgs = importlib.import_module(f"{package}.msg")
    srvs = importlib.import_module(f"{package}.srv")
    m = [getattr(msgs, p.stem) for p in sorted((share / "msg").glob("*.msg"))]
    s = [getattr(srvs, p.stem) for p in sorted((share / "srv").glob("*.srv"))]
    return m, s


def seed_of(obj: Any) -> int:
    """A stable seed from a message's content (its repr)."""
    import zlib

    return zlib.crc32(repr(obj).encode())
