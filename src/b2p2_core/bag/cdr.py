"""Fast CDR decoders for the few high-rate types the analysis reads, ROS-free.

Little-endian XCDR1 (what rmw_fastrtps writes): a 4-byte encapsulation header, then
fields aligned on their size relative to the end of that header. Only the fields the
analysis needs are extracted; anything else goes through the generic decoder
(reader.Decoder, built from the bag's own schemas).
"""

from __future__ import annotations

import struct
from typing import Any

_U32 = struct.Struct("<I")
_I32U32 = struct.Struct("<iI")
_4D = struct.Struct("<4d")


class CdrError(ValueError):
    """A message too short or malformed for its type."""


def _check(data: bytes) -> None:
    if len(data) < 12 or data[1] not in (0x01, 0x03):  # CDR_LE / PL_CDR_LE
        raise CdrError("not little-endian CDR")


def _string_end(data: bytes, pos: int) -> int:
    """Position after a CDR string that starts (aligned) at ``pos`` (absolute offset)."""
    (n,) = _U32.unpack_from(data, pos)
    return pos + 4 + n


def _align(pos: int, a: int) -> int:
    # alignment is relative to the CDR stream start (offset 4)
    return 4 + ((pos - 4 + a - 1) & ~(a - 1))


def header_stamp_ns(data: bytes) -> int:
    """std_msgs/Header.stamp of a message starting with a Header, ns."""
    _check(data)
    sec, nsec = _I32U32.unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec


def imu_stamp_orientation(data: bytes) -> tuple[int, float, float, float, float]:
    """sensor_msgs/Imu → (stamp ns, qx, qy, qz, qw)."""
    _check(data)
    sec, nsec = _I32U32.unpack_from(data, 4)
    pos = _align(_string_end(data, 12), 8)
    if pos + 32 > len(data):
        raise CdrError("Imu too short")
    x, y, z, w = _4D.unpack_from(data, pos)
    return sec * 1_000_000_000 + nsec, x, y, z, w


def joint_state(data: bytes, cache: dict[str, Any] | None = None
                ) -> tuple[int, list[str], tuple[float, ...], tuple[float, ...]]:
    """sensor_msgs/JointState → (stamp ns, names, positions, velocities).

    ``cache`` (a dict kept by the caller) remembers the serialized name list of the last
    message: when the next one carries the same bytes, the names are not parsed again.
    """
    _check(data)
    sec, nsec = _I32U32.unpack_from(data, 4)
    start = _align(_string_end(data, 12), 4)
    blob = cache.get("blob") if cache is not None else None
    if blob is not None and cache is not None and data.startswith(blob, start):
        names, pos = cache["names"], start + len(blob)
    else:
        pos = start
        (n,) = _U32.unpack_from(data, pos)
        pos += 4
        names = []
        for _ in range(n):
            pos = _align(pos, 4)
            (k,) = _U32.unpack_from(data, pos)
            names.append(data[pos + 4:pos + 4 + k - 1].decode("utf-8", "replace"))
            pos += 4 + k
        if cache is not None and (start - 4) % 8 == 0:  # same alignment context next time
            cache["blob"], cache["names"] = bytes(data[start:pos]), names
    arrays = []
    for _ in range(2):
        pos = _align(pos, 4)
        (m,) = _U32.unpack_from(data, pos)
        pos += 4
        if m:
            pos = _align(pos, 8)
        if pos + 8 * m > len(data):
            raise CdrError("JointState too short")
        arrays.append(struct.unpack_from(f"<{m}d", data, pos))
        pos += 8 * m
    return sec * 1_000_000_000 + nsec, names, arrays[0], arrays[1]
