"""ROS-side helpers shared by the recorder and the player (QoS and type conversions, the
spin-until-stopped main loop)."""

from __future__ import annotations

import contextlib
import importlib
import math
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

from rclpy.duration import Duration
from rclpy.exceptions import InvalidHandle
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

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


class TakeLoop:
    """Takes every message of a changing set of raw subscriptions, on its own thread.

    rclpy's Python executor rebuilds its wait set for every callback it runs (about a third
    of a core for the ~850 messages a second of the main job); this loop waits once for all
    the subscriptions and then drains each ready one. The subscriptions must belong to a node
    that no executor spins (they would wake it for nothing). ``add(sub, record)``: from then on
    ``record(data, info)`` gets each message of ``sub`` (raw bytes, the rmw message info dict),
    on this loop's thread; ``on_batch()`` runs after each wake-up's messages.

    ``batch_period_s`` > 0: the loop wakes at most once per that period and takes what came
    meanwhile. Every wake-up of a thread costs CPU (about 50-150 µs each on a small VM), and
    the messages wait in their DDS history (the subscriptions' depth must hold a period of
    them), so batching trades that latency for one wake-up per period instead of one per
    message.
    """

    def __init__(self, context: Any, drain_max: int = 64, wait_s: float = 0.1, batch_period_s: float = 0.0,
                 on_batch: Callable[[], None] | None = None) -> None:
        self._context = context
        self._drain_max = drain_max
        self._wait_ns = int(wait_s * 1e9)
        self._batch_period_s = max(0.0, float(batch_period_s))
        self._on_batch = on_batch
        self._subs: dict[Any, Callable[[bytes, dict], None]] = {}
        self._generation = 0  # bumped whenever _subs changes
        self._lock = threading.Lock()
        self._changed = GuardCondition(None, None, context=context)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="take-loop", daemon=True)
        self.errors = 0
        self.last_error = ""

    def start(self) -> None:
        self._thread.start()

    def add(self, sub: Any, record: Callable[[bytes, dict], None]) -> None:
        with self._lock:
            self._subs[sub] = record
            self._generation += 1
        self._changed.trigger()

    def remove(self, sub: Any) -> None:
        with self._lock:
            self._subs.pop(sub, None)
            self._generation += 1
        self._changed.trigger()

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        self._changed.trigger()
        if self._thread.is_alive():
            self._thread.join(timeout)

    def _drain(self, entries: list[tuple[Any, Any, Any, Callable[[bytes, dict], None]]], most: int | None) -> None:
        """Take up to ``most`` (None: all) messages of each (handle, pointer, type, record)."""
        for handle, _, msg_type, record in entries:
            n = 0
            while most is None or n < most:
                taken = handle.take_message(msg_type, True)
                if taken is None:
                    break
                record(*taken)
                n += 1
        if self._on_batch is not None:
            self._on_batch()

    def _run(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                items = list(self._subs.items())
                generation = self._generation
            try:
                # The handles are held (not destroyed while we use them) and the wait set kept
                # until the set of subscriptions changes: add/remove bump the generation and
                # trigger the guard condition, which ends the inner loop.
                with contextlib.ExitStack() as held:
                    live = []
                    for sub, record in items:
                        try:
                            held.enter_context(sub.handle)
                            live.append((sub.handle, sub.handle.pointer, sub.msg_type, record))
                        except InvalidHandle:
                            continue
                    held.enter_context(self._changed.handle)
                    held.enter_context(self._context.handle)
                    ws = _rclpy.WaitSet(len(live), 1, 0, 0, 0, 0, self._context.handle)
                    woke = -math.inf
                    while not self._stop.is_set() and generation == self._generation:
                        rest = woke + self._batch_period_s - time.monotonic()
                        if rest > 0 and self._stop.wait(rest):
                            break
                        ws.clear_entities()
                        for handle, _, _, _ in live:
                            ws.add_subscription(handle)
                        ws.add_guard_condition(self._changed.handle)
                        ws.wait(self._wait_ns)
                        if not self._context.ok():
                            return
                        ready = ws.get_ready_entities("subscription")
                        if not ready:
                            continue
                        woke = time.monotonic()
                        self._drain([entry for entry in live if entry[1] in ready], self._drain_max)
                    if self._stop.is_set() and self._context.ok():
                        # what came during the last batch period is recorded too
                        self._drain(live, None)
            except Exception as exc:  # noqa: BLE001 - keep taking the other topics
                self.errors += 1
                self.last_error = f"{type(exc).__name__}: {exc}"
                if not self._context.ok():
                    return
