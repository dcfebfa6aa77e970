"""Synthetic climb bags with known mass transfers (tests, benchmarks, docs), ROS-free.

The chassis inclination follows rises and raised-cosine falls: a fall of amplitude A
over T seconds has max rate πA/(2T), mean rate A/T and mean acceleration 0 — numbers an
analysis must find again. Messages are serialised with rosbags' type store (an encoder
independent of the reader under test) and written with BagWriter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from . import qos as qos_mod
from .msgdefs import message_definition
from .writer import BagWriter, TopicSpec

#: bytes of uncompressed messages per chunk of the synthetic bag (several chunks)
SYNTHETIC_CHUNK_SIZE = 1 << 16


@dataclass
class Transfer:
    """A rise of the chassis (front climbing) then a mass transfer (raised-cosine fall)."""

    rise_start: float  # s
    rise_time: float  # s
    fall_start: float  # s
    fall_time: float  # s
    amplitude: float  # deg

    @property
    def max_rate(self) -> float:
        return math.pi * self.amplitude / (2.0 * self.fall_time)

    @property
    def mean_rate(self) -> float:
        return self.amplitude / self.fall_time


@dataclass
class ClimbSpec:
    duration: float = 14.0
    imu_hz: float = 100.0
    joint_hz: float = 50.0
    transfers: list[Transfer] = field(default_factory=lambda: [
        Transfer(1.0, 1.5, 3.0, 2.0, 20.0), Transfer(5.5, 1.5, 7.5, 1.0, 25.0), Transfer(9.0, 1.5, 11.0, 2.0, 30.0)])
    climber_states: list[tuple[float, int]] = field(default_factory=lambda: [(0.0, 1), (1.0, 2), (8.5, 3), (13.0, 4)])
    gap: tuple[float, float] | None = (6.0, 6.5)  # s: imu/front stays silent in this window
    rejected_frames: int = 7
    speed: float = 0.13  # m/s, track speed
    start_ns: int = 1_700_000_000_000_000_000


def inclination_deg(spec: ClimbSpec, t: np.ndarray) -> np.ndarray:
    beta = np.zeros_like(t)
    for tr in spec.transfers:
        up = np.clip((t - tr.rise_start) / tr.rise_time, 0.0, 1.0)
        rise = tr.amplitude * (1.0 - np.cos(np.pi * up)) / 2.0
        down = np.clip((t - tr.fall_start) / tr.fall_time, 0.0, 1.0)
        fall = tr.amplitude * (1.0 - np.cos(np.pi * down)) / 2.0
        beta += np.where(t < tr.fall_start, rise, tr.amplitude - fall) * (t >= tr.rise_start)
    return beta


def _typestore() -> Any:
    ts = get_typestore(Stores.ROS2_JAZZY)
    for name in ("b2p2_msgs/msg/ClimberState", "b2p2_msgs/msg/SensorBoardStatus", "b2p2_msgs/msg/TensionState"):
        try:
            text = message_definition(name).text.split("=" * 80)[0]
        except LookupError:
            continue
        ts.register(get_types_from_msg(text, name))
    return ts


def write_climb_bag(path: str | Path, spec: ClimbSpec | None = None) -> dict[str, Any]:
    """Write the synthetic bag; returns the expected figures."""
    spec = spec or ClimbSpec()
    ts = _typestore()
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]

    def header(t: float, frame: str) -> Any:
        ns = spec.start_ns + int(round(t * 1e9))
        return Header(Time(ns // 1_000_000_000, ns % 1_000_000_000), frame)

    # chunks closed by size only, not by wall time: the same file on every run
    w = BagWriter(path, overwrite=True, chunk_size=SYNTHETIC_CHUNK_SIZE, chunk_interval=math.inf)
    reliable = [qos_mod.make_profile(depth=10)]
    latched = [qos_mod.make_profile(depth=1, durability="transient_local")]
    w.add_topic(TopicSpec("/imu/chassis", "sensor_msgs/msg/Imu", reliable))
    w.add_topic(TopicSpec("/imu/front", "sensor_msgs/msg/Imu", reliable))
    w.add_topic(TopicSpec("/joint_states", "sensor_msgs/msg/JointState", reliable))
    have_b2p2 = "b2p2_msgs/msg/ClimberState" in ts.types
    if have_b2p2:
        w.add_topic(TopicSpec("/stair_climber/state", "b2p2_msgs/msg/ClimberState", latched))
        w.add_topic(TopicSpec("/sensor_board/status", "b2p2_msgs/msg/SensorBoardStatus", reliable))
    zeros9 = np.zeros(9)
    V3, Quat = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    events: list[tuple[float, str, bytes]] = []
    ti = np.arange(0.0, spec.duration, 1.0 / spec.imu_hz)
    beta = np.radians(inclination_deg(spec, ti))
    for t, b in zip(ti, beta):
        pitch = -b  # REP 103
        q = Quat(0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2))
        msg = T["sensor_msgs/msg/Imu"](header(t, "chassis_imu_link"), q, zeros9, V3(0, 0, 0), zeros9, V3(0, 0, 0), zeros9)
        events.append((t, "/imu/chassis", bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/Imu"))))
        if spec.gap is None or not (spec.gap[0] <= t < spec.gap[1]):
            qf = Quat(0.0, 0.0, 0.0, 1.0)
            msg = T["sensor_msgs/msg/Imu"](header(t, "front_imu_link"), qf, zeros9, V3(0, 0, 0), zeros9, V3(0, 0, 0), zeros9)
            events.append((t, "/imu/front", bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/Imu"))))
    wv = spec.speed / 0.06
    for t in np.arange(0.0, spec.duration, 1.0 / spec.joint_hz):
        msg = T["sensor_msgs/msg/JointState"](
            header(t, ""), ["left_track_joint", "right_track_joint", "front_joint", "elongation_joint"],
            np.array([wv * t, wv * t, 0.0, 0.1]), np.array([wv, wv, 0.0, 0.0]), np.zeros(0))
        events.append((t, "/joint_states", bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/JointState"))))
    if have_b2p2:
        for t, state in spec.climber_states:
            done = sum(1 for tr in spec.transfers if tr.fall_start + tr.fall_time <= t)
            msg = T["b2p2_msgs/msg/ClimberState"](header(t, ""), state, state not in (0, 4, 5), False, "synthetic",
                                                  0.5, 0.0, 0.0, 0.13, done, "synthetic")
            events.append((t, "/stair_climber/state", bytes(ts.serialize_cdr(msg, "b2p2_msgs/msg/ClimberState"))))
        for k, t in enumerate(np.arange(0.0, spec.duration, 1.0)):
            rej = min(spec.rejected_frames, k)
            msg = T["b2p2_msgs/msg/SensorBoardStatus"](header(t, ""), True, "/dev/pts/9", 1, 50 * k, rej, rej, 0, 0, 0,
                                                      0, 0, 50.0)
            events.append((t, "/sensor_board/status", bytes(ts.serialize_cdr(msg, "b2p2_msgs/msg/SensorBoardStatus"))))
    events.sort(key=lambda e: e[0])
    for t, topic, data in events:
        ns = spec.start_ns + int(round(t * 1e9))
        w.write(topic, data, ns, ns)
    w.close()
    return {
        "transfers": [{"start": tr.fall_start, "end": tr.fall_start + tr.fall_time, "max_rate": tr.max_rate,
                       "mean_rate": tr.mean_rate, "max_inclination": tr.amplitude} for tr in spec.transfers],
        "steps": len(spec.transfers),
        "rejected_frames": spec.rejected_frames,
        "gap": spec.gap,
        "messages": len(events),
    }
