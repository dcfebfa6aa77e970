"""ROS-side helpers shared by the recorder and the player (QoS and type conversions, the
spin-until-stopped main loop)."""

from __future__ import annotations

import importlib
import signal
import threading
from typing import Any, Callable, Mapping

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from b2p2_core.bag import qos as qos_mod

_INFINITE_NS = qos_mod.INFINITE["sec"] * 1_000_000_000 + qos_mod.INFINITE["nsec"]


def message_class(type_name: str) -> Any:
    """The Python class of ``pkg/msg/Type`` (ImportError / AttributeError if not installed)."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _dur(d: Any) -> dict[str, int]:
    ns = d.nanoseconds if hasattr(d, "nanoseconds") else int(d)
    if ns <= 0 or ns >= _INFINITE_NS or ns >= (2**31 - 1) * 1_000_000_000:
        return dict(qos_mod.INFINITE)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def profile_from_rclpy(q: QoSProfile) -> dict[str, Any]:
    """rclpy QoSProfile (e.g. of a publisher endpoint) → rosbag2 profile dict."""
    return qos_mod.make_profile(
        history=q.history.name.lower(), depth=q.depth, reliability=q.reliability.name.lower(),
        durability=q.durability.name.lower(), deadline=_dur(q.deadline), lifespan=_dur(q.lifespan),
        liveliness=q.liveliness.name.lower(), liveliness_lease_duration=_dur(q.liveliness_lease_duration),
        avoid_ros_namespace_conventions=q.avoid_ros_namespace_conventions)


def _policy(enum: Any, value: str, default: Any) -> Any:
    try:
        return enum[value.upper()]
    except KeyError:
        return default


def rclpy_from_profile(p: Mapping[str, Any], depth: int | None = None) -> QoSProfile:
    """rosbag2 profile dict → rclpy QoSProfile (unknown / infinite values → defaults)."""
    p = qos_mod.normalise(p)
    history = _policy(HistoryPolicy, p["history"], HistoryPolicy.KEEP_LAST)
    if history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL):
        history = HistoryPolicy.KEEP_LAST
    q = QoSProfile(history=history, depth=max(1, int(depth if depth is not None else (p["depth"] or 10))))
    rel = _policy(ReliabilityPolicy, p["reliability"], ReliabilityPolicy.RELIABLE)
    q.reliability = rel if rel in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT) else ReliabilityPolicy.RELIABLE
    dur = _policy(DurabilityPolicy, p["durability"], DurabilityPolicy.VOLATILE)
    q.durability = dur if dur in (DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL) else DurabilityPolicy.VOLATILE
    live = _policy(LivelinessPolicy, p["liveliness"], LivelinessPolicy.AUTOMATIC)
    q.liveliness = live if live in (LivelinessPolicy.AUTOMATIC, LivelinessPolicy.MANUAL_BY_TOPIC) else LivelinessPolicy.AUTOMATIC
    for key in ("deadline", "lifespan", "liveliness_lease_duration"):
        d = p[key]
        if d != qos_mod.INFINITE:
            setattr(q, key, Duration(seconds=d["sec"], nanoseconds=d["nsec"]))
    return q


def stop_on_signals(stop: threading.Event, on_stop: Callable[[], None] | None = None) -> None:
    """SIGINT and SIGTERM set ``stop`` (then call ``on_stop``, e.g. to wake a waiting thread).

    Use with ``rclpy.init(signal_handler_options=SignalHandlerOptions.NO)``, so that the node
    can finish its work (close a bag...) before rclpy shuts down.
    """
    def handler(_signum: int, _frame: Any) -> None:
        stop.set()
        if on_stop is not None:
            on_stop()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def spin_until_stopped(node: Any, stop: threading.Event, finish: Callable[[], None], period: float = 0.1) -> None:
    """Spin ``node`` on a single-threaded executor until ``stop`` is set or rclpy shuts down.

    Then set ``stop``, run ``finish()`` (join threads, close files, last status...) and,
    even if ``finish`` raises, shut down the executor, destroy the node and shut rclpy down.
    ``period`` (s) bounds how long a stop request waits.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=period)
    finally:
        stop.set()
        try:
            finish()
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()
