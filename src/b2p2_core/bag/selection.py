"""Topic selection (names, regular expressions, exclusions), shared by recorder and player."""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field

# Always-skipped topics of the ROS graph itself (rosbag2 skips them unless asked by name).
GRAPH_TOPICS = frozenset({"/parameter_events", "/rosout"})


@dataclass
class TopicSelection:
    """Which topics to take.

    Explicit ``topics`` and ``regex`` matches are taken; with neither, every topic is
    (``all_topics``). ``exclude_topics`` and ``exclude_regex`` always win. Hidden topics
    (a name part starting with "_") and /rosout, /parameter_events are skipped unless
    named explicitly or ``include_hidden``. Regexes match the whole name (re.fullmatch).
    """

    topics: list[str] = field(default_factory=list)
    regex: str = ""
    exclude_topics: list[str] = field(default_factory=list)
    exclude_regex: str = ""
    all_topics: bool | None = None
    include_hidden: bool = False

    def __post_init__(self) -> None:
        self.topics = [normalise_topic(t) for t in self.topics]
        self.exclude_topics = [normalise_topic(t) for t in self.exclude_topics]
        self._re = re.compile(self.regex) if self.regex else None
        self._ex = re.compile(self.exclude_regex) if self.exclude_regex else None
        if self.all_topics is None:
            self.all_topics = not self.topics and not self.regex

    def wants(self, topic: str) -> bool:
        if topic in self.exclude_topics or (self._ex is not None and self._ex.fullmatch(topic)):
            return False
        if topic in self.topics:
            return True
        hidden = topic in GRAPH_TOPICS or any(part.startswith("_") for part in topic.split("/"))
        if hidden and not self.include_hidden:
            return False
        if self._re is not None and self._re.fullmatch(topic):
            return True
        return bool(self.all_topics)

    def filter(self, topics: Iterable[str]) -> list[str]:
        return [t for t in topics if self.wants(t)]


def normalise_topic(topic: str, namespace: str = "/") -> str:
    """Absolute topic name: relative names are resolved in ``namespace``."""
    topic = topic.strip()
    if topic.startswith("/"):
        return topic
    ns = namespace if namespace.endswith("/") else namespace + "/"
    return ns + topic


def parse_remaps(items: Iterable[str]) -> dict[str, str]:
    """``from:=to`` pairs (ros2 bag play --remap) → {"/from": "/to"}."""
    out: dict[str, str] = {}
    for item in items:
        if ":=" not in item:
            raise ValueError(f"remap {item!r} is not of the form from:=to")
        a, b = item.split(":=", 1)
        out[normalise_topic(a)] = normalise_topic(b)
    return out
