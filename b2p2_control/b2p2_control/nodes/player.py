"""player: replay a rosbag2 MCAP bag onto its topics with the recorded timing.

Messages go out serialized (no decoding) at their recorded log times scaled by --rate,
from --start-offset for --duration, optionally in a loop. Each topic is published with
the QoS its recorded publishers offered: reliable unless one was best effort,
transient_local when all were (latched topics stay latched for late subscribers).
--clock publishes rosgraph_msgs/Clock (the bag time) on /clock at the given rate, so
nodes with use_sim_time follow the replay. Services player/pause, player/resume,
player/toggle_paused (std_srvs/Trigger); topic player/status (std_msgs/String, JSON).
Exit code: 0 at the end or on SIGINT / SIGTERM, 1 if playback failed (error logged and in
player/status "error"), 2 on a bag that cannot be opened.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from typing import Any

from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from std_srvs.srv import Trigger

from b2p2_control.bag_ros import message_class
from b2p2_control.dds_teardown import exit_status
from b2p2_control.node_runtime import init_ros, spin_until_stopped, stop_on_signals, without_ros_args
from b2p2_core.bag import qos as qos_mod
from b2p2_core.bag.reader import BagReader
from b2p2_core.bag.selection import TopicSelection, parse_remaps
from b2p2_core.signal_flag import SignalFlag

EPILOG = "Example: player bags/stair_climb --rate 2 --topics /imu/chassis /joint_states --clock 100"


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="player", description=__doc__.split("\n\n")[0], epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag", help="bag directory or .mcap file")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="playback rate factor (> 0)")
    p.add_argument("-l", "--loop", action="store_true", help="replay forever")
    p.add_argument("--start-offset", type=float, default=0.0, help="start this many seconds into the bag")
    p.add_argument("--duration", type=float, default=0.0, help="play this many seconds of bag time (0: to the end)")
    p.add_argument("--topics", nargs="*", default=[], help="only these topics")
    p.add_argument("-e", "--regex", default="", help="only topics matching this regex")
    p.add_argument("-x", "--exclude-regex", default="", help="skip topics matching this regex")
    p.add_argument("--exclude-topics", nargs="*", default=[], help="skip these topics")
    p.add_argument("-m", "--remap", nargs="*", default=[], help="from:=to topic remappings")
    p.add_argument("--clock", type=float, nargs="?", const=100.0, default=0.0,
                   help="publish /clock at this rate, Hz (default off; bare --clock: 100)")
    p.add_argument("--start-paused", action="store_true", help="wait for player/resume")
    p.add_argument("--delay", type=float, default=0.0, help="wait this long after creating publishers, s")
    p.add_argument("--wait-for-subscribers", type=float, default=0.0,
                   help="wait up to this long for every non-latched topic to have a subscriber, s")
    p.add_argument("--publisher-depth", type=int, default=100,
                   help="history depth of the (non-latched) publishers, default 100: a subscriber whose discovery "
                        "completes a moment after the player saw it still gets what was published meanwhile "
                        "(reliable topics resend from this history)")
    p.add_argument("--keep-alive", type=float, default=0.0,
                   help="keep publishers (latched topics) alive this long after the end, s")
    args = p.parse_args(argv)
    if not args.rate > 0:
        p.error("--rate must be > 0")
    if args.publisher_depth < 1:
        p.error("--publisher-depth must be >= 1")
    return args


class Timeline:
    """Maps bag time to wall time under a rate factor and pauses (monotonic clock, ns)."""

    def __init__(self, rate: float, paused: bool) -> None:
        self.rate = rate
        self.paused = paused
        self._bag0 = 0
        self._wall0 = time.monotonic_ns()
        self._paused_at = self._wall0
        self.cond = threading.Condition()

    def start(self, bag_time: int) -> None:
        with self.cond:
            self._bag0 = bag_time
            self._wall0 = time.monotonic_ns()
            self._paused_at = self._wall0

    def bag_now(self) -> int:
        wall = self._paused_at if self.paused else time.monotonic_ns()
        return self._bag0 + int((wall - self._wall0) * self.rate)

    def set_paused(self, paused: bool) -> bool:
        with self.cond:
            changed = paused != self.paused
            if changed and paused:
                self._paused_at = time.monotonic_ns()
            elif changed:
                self._wall0 += time.monotonic_ns() - self._paused_at
            self.paused = paused
            self.cond.notify_all()
            return changed

    def wait_until(self, bag_time: int, stop: SignalFlag) -> bool:
        """Block until the timeline reaches ``bag_time``; False if stopped."""
        with self.cond:
            while not stop.is_set():
                if not self.paused:
                    due = self._wall0 + (bag_time - self._bag0) / self.rate
                    left = due - time.monotonic_ns()
                    if left <= 0:
                        return True
                    self.cond.wait(min(left / 1e9, 0.1))
                else:
                    self.cond.wait(0.1)
            return False


def main(argv: list[str] | None = None) -> int:
    raw_argv = list(sys.argv if argv is None else ["player", *argv])
    args = parse_args(without_ros_args(raw_argv))

    try:
        reader = BagReader(args.bag)
        remaps = parse_remaps(args.remap)
        selection = TopicSelection(args.topics, args.regex, args.exclude_topics, args.exclude_regex,
                                   include_hidden=True)
    except (FileNotFoundError, ValueError, OSError) as exc:
        print(f"player: {exc}", file=sys.stderr)
        return 2

    init_ros(raw_argv)
    node = Node("player")
    log = node.get_logger()
    publishers: dict[str, Any] = {}
    latched: set[str] = set()
    for t in reader.topics.values():
        if not selection.wants(t.name) or t.message_count == 0:
            continue
        if args.clock and t.name == "/clock":
            continue  # the player's own /clock replaces the recorded one
        try:
            cls = message_class(t.type)
        except (ImportError, AttributeError, ValueError) as exc:
            log.warning(f"not playing {t.name}: type {t.type} not importable ({exc})")
            continue
        profiles = t.offered_qos_profiles
        q = QoSProfile(depth=args.publisher_depth)
        if profiles and any(p["reliability"] == "best_effort" for p in profiles):
            q.reliability = ReliabilityPolicy.BEST_EFFORT
        if qos_mod.is_latched(profiles):
            q.durability = DurabilityPolicy.TRANSIENT_LOCAL
            q.depth = 1  # what a late subscriber gets: the last state, like the original latch
            latched.add(t.name)
        target = remaps.get(t.name, t.name)
        publishers[t.name] = node.create_publisher(cls, target, q)
        log.info(f"{t.name} -> {target} [{t.type}] {q.reliability.name.lower()} {q.durability.name.lower()}")

    clock_pub = node.create_publisher(Clock, "/clock", 10) if args.clock else None
    status_pub = node.create_publisher(String, "player/status", 10)
    stop = SignalFlag()  # set by the signal handlers: no lock
    timeline = Timeline(args.rate, args.start_paused)
    counters: dict[str, Any] = {"published": 0, "loops": 0, "done": False, "error": ""}

    def svc(paused: bool | None):
        def handler(_req: Any, resp: Any) -> Any:
            target = (not timeline.paused) if paused is None else paused
            changed = timeline.set_paused(target)
            resp.success = True
            resp.message = ("paused" if target else "playing") + ("" if changed else " (unchanged)")
            return resp
        return handler

    node.create_service(Trigger, "player/pause", svc(True))
    node.create_service(Trigger, "player/resume", svc(False))
    node.create_service(Trigger, "player/toggle_paused", svc(None))

    start_ns = reader.start_ns + int(args.start_offset * 1e9)
    end_ns = start_ns + int(args.duration * 1e9) if args.duration > 0 else reader.end_ns

    def publish_clock() -> None:
        if clock_pub is not None:
            msg = Clock()
            now = max(timeline.bag_now(), start_ns)
            msg.clock.sec, msg.clock.nanosec = divmod(min(now, end_ns), 1_000_000_000)
            clock_pub.publish(msg)

    def publish_status() -> None:
        status_pub.publish(String(data=json.dumps({
            "bag": str(reader.path), "paused": timeline.paused, "rate": args.rate, "published": counters["published"],
            "loops": counters["loops"], "bag_time": timeline.bag_now() / 1e9, "done": counters["done"],
            "error": counters["error"]})))

    steady = RosClock(clock_type=ClockType.STEADY_TIME)
    if clock_pub is not None:
        node.create_timer(1.0 / args.clock, publish_clock, clock=steady)
    node.create_timer(0.5, publish_status, clock=steady)

    def play() -> None:
        """The player thread: an exception (unreadable chunk, vanished file...) is logged and
        stops the node with a non-zero exit code instead of leaving it spinning."""
        try:
            _play()
        except Exception as exc:  # noqa: BLE001 - any failure of the playback ends the process
            counters["error"] = f"{type(exc).__name__}: {exc}"
            log.error(f"playback failed after {counters['published']} messages: {counters['error']}")
            stop.set()

    def _play() -> None:
        if args.delay > 0:
            stop.wait(args.delay)
        deadline = time.monotonic() + args.wait_for_subscribers
        while args.wait_for_subscribers > 0 and time.monotonic() < deadline and not stop.is_set():
            if all(p.get_subscription_count() > 0 for n, p in publishers.items() if n not in latched):
                break
            stop.wait(0.01)
        # latched topics: their last state before the start offset is published first
        if latched and start_ns > reader.start_ns:
            last: dict[str, bytes] = {}
            for m in reader.messages(topics=sorted(latched), end_ns=start_ns - 1):
                last[m.topic] = m.data
            for topic, data in last.items():
                publishers[topic].publish(data)
                counters["published"] += 1
        while not stop.is_set():
            timeline.start(start_ns)
            publish_clock()
            for m in reader.messages(topics=list(publishers), start_ns=start_ns, end_ns=end_ns):
                if not timeline.wait_until(m.log_time, stop):
                    return
                publishers[m.topic].publish(m.data)
                counters["published"] += 1
            counters["loops"] += 1
            if not args.loop:
                break
        counters["done"] = True
        publish_clock()
        if args.keep_alive > 0:
            stop.wait(args.keep_alive)
        stop.set()

    def wake() -> None:
        with timeline.cond:
            timeline.cond.notify_all()

    def finish() -> None:
        player.join(timeout=5.0)
        publish_status()
        log.info(f"published {counters['published']} messages ({counters['loops']} loop(s))")

    stop_on_signals(stop, wake)
    player = threading.Thread(target=play, name="bag-player", daemon=True)
    player.start()
    spin_until_stopped(node, stop, finish, period=0.05)
    return exit_status(1 if counters["error"] else 0)


if __name__ == "__main__":
    sys.exit(main())
