"""QoS profiles as rosbag2 stores them (metadata version 9), ROS-free.

A profile is a plain dict with the keys of rosbag2's ``offered_qos_profiles``:
history, depth, reliability, durability, deadline, lifespan, liveliness,
liveliness_lease_duration, avoid_ros_namespace_conventions. Enumerations are lower-case
strings ("keep_last", "reliable", "transient_local", "automatic"); durations are
``{sec, nsec}`` with rosbag2's "infinite" (9223372036 s 854775807 ns) for unset ones.
Older bags with integer enumerations are read too.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import yaml

INFINITE = {"sec": 9223372036, "nsec": 854775807}
_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"}
_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"}
_LIVELINESS = {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown", 5: "best_available"}


def _enum(value: Any, table: Mapping[int, str], default: str) -> str:
    if isinstance(value, bool):
        return default
    if isinstance(value, int):
        return table.get(value, "unknown")
    if isinstance(value, str) and value:
        v = value.strip().lower()
        # rclpy enum names ("RELIABLE", "ReliabilityPolicy.RELIABLE") are accepted too
        return v.rsplit(".", 1)[-1]
    return default


def _duration(value: Any) -> dict[str, int]:
    if isinstance(value, Mapping):
        sec, nsec = int(value.get("sec", 0)), int(value.get("nsec", value.get("nanosec", 0)))
    elif isinstance(value, (int, float)):
        ns = int(value)
        sec, nsec = divmod(ns, 1_000_000_000)
    else:
        return dict(INFINITE)
    if (sec, nsec) == (0, 0) or sec >= INFINITE["sec"] or sec >= 2**31 - 1:
        return dict(INFINITE)  # 0 = "default" for the rmw, stored as infinite like rosbag2
    return {"sec": sec, "nsec": nsec}


def make_profile(history: Any = "keep_last", depth: int = 10, reliability: Any = "reliable",
                 durability: Any = "volatile", deadline: Any = None, lifespan: Any = None,
                 liveliness: Any = "automatic", liveliness_lease_duration: Any = None,
                 avoid_ros_namespace_conventions: bool = False) -> dict[str, Any]:
    """A normalised profile dict (see the module docstring)."""
    return {
        "history": _enum(history, _HISTORY, "keep_last"),
        "depth": int(depth),
        "reliability": _enum(reliability, _RELIABILITY, "reliable"),
        "durability": _enum(durability, _DURABILITY, "volatile"),
        "deadline": _duration(deadline),
        "lifespan": _duration(lifespan),
        "liveliness": _enum(liveliness, _LIVELINESS, "automatic"),
        "liveliness_lease_duration": _duration(liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def normalise(profile: Mapping[str, Any]) -> dict[str, Any]:
    """Normalise a profile read from a bag (string or integer enumerations)."""
    return make_profile(**{k: profile[k] for k in profile if k in {
        "history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
        "liveliness_lease_duration", "avoid_ros_namespace_conventions"}})


def dump_profiles(profiles: Iterable[Mapping[str, Any]]) -> str:
    """YAML text of a profile list, as in a channel's ``offered_qos_profiles`` metadata."""
    items = [normalise(p) for p in profiles]
    if not items:
        return ""
    return yaml.safe_dump(items, sort_keys=False, default_flow_style=False).rstrip("\n")


def parse_profiles(value: str | Iterable[Mapping[str, Any]] | None) -> list[dict[str, Any]]:
    """Profiles from a channel metadata string or a metadata.yaml list; [] if empty/garbage."""
    if not value:
        return []
    if isinstance(value, str):
        try:
            loaded = yaml.safe_load(value)
        except yaml.YAMLError:
            return []
    else:
        loaded = list(value)
    if not isinstance(loaded, list):
        return []
    return [normalise(p) for p in loaded if isinstance(p, Mapping)]


def is_latched(profiles: Iterable[Mapping[str, Any]]) -> bool:
    """True when every offered profile is transient_local (a "latched" topic)."""
    items = [normalise(p) for p in profiles]
    return bool(items) and all(p["durability"] == "transient_local" for p in items)


def adapted_profile(offered: Iterable[Mapping[str, Any]], depth: int = 100) -> dict[str, Any]:
    """The subscription profile compatible with every offered profile (rosbag2's rule).

    Reliable only if all publishers are reliable (a reliable reader cannot match a
    best-effort writer); transient_local only if all are (so latched samples arrive; a
    transient_local reader cannot match a volatile writer). Depth ``depth``, keep_last.
    """
    items = [normalise(p) for p in offered]
    reliable = bool(items) and all(p["reliability"] == "reliable" for p in items)
    latched = bool(items) and all(p["durability"] == "transient_local" for p in items)
    return make_profile(depth=depth, reliability="reliable" if reliable else "best_effort",
                        durability="transient_local" if latched else "volatile")
