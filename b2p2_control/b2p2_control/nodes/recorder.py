"""recorder: record topics into a rosbag2-compatible MCAP bag (b2p2_core.bag.BagWriter).

Subscribes with raw (serialized) subscriptions, so nothing is decoded. Topics are found by
periodic graph discovery (topics that appear later are recorded from their first
publisher on), and each subscription takes the QoS its publishers offer: reliable only if
all of them are, transient_local only if all of them are (latched topics come with their
stored samples). When a new publisher needs a weaker QoS, the subscription is re-created.
Lost messages per topic come from the publisher-side sequence numbers of the rmw message
info (see b2p2_core.bag.sequence). A take loop (b2p2_control.bag_ros.TakeLoop) waits on
all the subscriptions at once, at most once per BATCH_PERIOD_S, and drains each ready one;
writing runs on its own thread behind a queue (one item per wake-up), so the taking thread
only takes. With use_sim_time a message's log time is the ROS clock when it was taken (at
most one batch period after its reception); on wall time, its reception time from the rmw.

Topics / services (relative names): recorder/status (b2p2_msgs/RecorderStatus),
recorder/pause, recorder/resume, recorder/split (std_srvs/Trigger).
Parameters: use_sim_time (log times from /clock), discovery_interval (s), status_rate (Hz).
SIGINT / SIGTERM: finish the bag (summary, metadata.yaml) and exit 0 (1 if any write failed).
Write errors (full disk...) are counted, logged at most every 5 s and published on
/diagnostics (diagnostic_msgs/DiagnosticArray, with the recorder/status rate); the recorder
goes on with the next messages.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import queue
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

from b2p2_core.signal_flag import SignalFlag

EPILOG = "Example: recorder -o /tmp/climb -e '/(imu|ir)/.*' -x '.*/status' --max-bag-duration 60"


#: messages taken from one topic per wake-up of the take loop, at most (bounds how long one topic holds it)
DRAIN_MAX = 64
#: s, the take loop wakes at most once per period (the recording depth holds far more than a period
#: of messages): one wake-up for all the messages of a period instead of one each
BATCH_PERIOD_S = 0.02
FULL_DISCOVERY_EVERY = 8     # discovery passes between two looks at every known topic's publishers


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="recorder", description=__doc__.split("\n\n")[0], epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("topics", nargs="*", help="topics to record (default: all, see -a)")
    p.add_argument("-o", "--output", default="", help="bag directory (default rosbag2_<date>-<time>)")
    p.add_argument("-a", "--all", action="store_true", help="record every topic (default when no topic/regex)")
    p.add_argument("-e", "--regex", default="", help="record topics whose full name matches this regex")
    p.add_argument("-x", "--exclude-regex", default="", help="do not record topics matching this regex")
    p.add_argument("--exclude-topics", nargs="*", default=[], help="do not record these topics")
    p.add_argument("--include-hidden-topics", action="store_true", help="also /rosout, /parameter_events, _hidden")
    p.add_argument("--max-bag-size", type=int, default=0, help="split when a file exceeds this many bytes (0: never)")
    p.add_argument("--max-bag-duration", type=float, default=0.0, help="split after this many seconds (0: never)")
    p.add_argument("--compression", choices=["zstd", "none"], default="zstd", help="MCAP chunk compression")
    p.add_argument("--chunk-size", type=int, default=1 << 20, help="chunk size before compression, bytes")
    p.add_argument("--chunk-interval", type=float, default=1.0,
                   help="close a chunk at least this often, s (bounds what a SIGKILL loses)")
    p.add_argument("--depth", type=int, default=5000,
                   help="subscription queue depth (the DDS buffer that rides out stalls of the executor)")
    p.add_argument("--start-paused", action="store_true", help="start paused (recorder/resume starts)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing bag directory")
    p.add_argument("--use-sim-time", action="store_true", help="log times from /clock (parameter use_sim_time)")
    p.add_argument("--discovery-interval", type=float, default=None, help="graph discovery period, s (default 0.25)")
    p.add_argument("--status-rate", type=float, default=None, help="recorder/status rate, Hz (default 1)")
    return p.parse_args(argv)


@dataclass
class TopicState:
    name: str
    type: str
    profiles: list[dict[str, Any]]
    subscription: Any = None
    sub_reliability: str = ""
    sub_durability: str = ""
    received: int = 0
    written: int = 0
    rate_mark: tuple[float, int] = (0.0, 0)  # (monotonic time, received) at the last status
    rate: float = 0.0
    tracker: Any = None


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.utilities import remove_ros_args

    raw_argv = list(sys.argv if argv is None else ["recorder", *argv])
    args = parse_args(remove_ros_args(raw_argv)[1:])

    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions
    from std_srvs.srv import Trigger

    from b2p2_control.bag_ros import (
        TakeLoop,
        message_class,
        profile_from_rclpy,
        rclpy_from_profile,
        spin_until_stopped,
        stop_on_signals,
    )
    from b2p2_control.polled_inputs import never_called
    from b2p2_core.bag import qos as qos_mod
    from b2p2_core.bag.selection import TopicSelection
    from b2p2_core.bag.sequence import SequenceTracker
    from b2p2_core.bag.writer import BagWriter, TopicSpec
    from b2p2_msgs.msg import RecorderStatus, TopicStatistics

    output = args.output or _dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    selection = TopicSelection(args.topics, args.regex, args.exclude_topics, args.exclude_regex,
                               True if args.all else None, args.include_hidden_topics)
    try:
        writer = BagWriter(output, compression=args.compression, chunk_size=args.chunk_size,
                           chunk_interval=args.chunk_interval, max_file_size=args.max_bag_size,
                           max_file_duration=args.max_bag_duration, overwrite=args.overwrite)
    except (FileExistsError, ValueError, OSError) as exc:
        print(f"recorder: {exc}", file=sys.stderr)
        return 2

    rclpy.init(args=raw_argv, signal_handler_options=SignalHandlerOptions.NO)
    node = Node("recorder")
    if args.use_sim_time:
        node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])
    discovery_interval = node.declare_parameter(
        "discovery_interval", 0.25,
        ParameterDescriptor(description="graph discovery period, s",
                            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=60.0)])).value
    status_rate = node.declare_parameter(
        "status_rate", 1.0,
        ParameterDescriptor(description="recorder/status rate, Hz",
                            floating_point_range=[FloatingPointRange(from_value=0.1, to_value=100.0)])).value
    if args.discovery_interval is not None:  # the command line wins over a params file
        discovery_interval = min(max(args.discovery_interval, 0.01), 60.0)
    if args.status_rate is not None:
        status_rate = min(max(args.status_rate, 0.1), 100.0)
    log = node.get_logger()

    topics: dict[str, TopicState] = {}
    skipped: dict[str, str] = {}
    qos_changes: dict[str, list[list[dict[str, Any]]]] = {}
    work: queue.SimpleQueue = queue.SimpleQueue()
    state = {"paused": bool(args.start_paused), "error": ""}
    stop = SignalFlag()  # set by the signal handlers: no lock
    sim_time = node.get_parameter("use_sim_time").value
    clock = node.get_clock()
    # The recording subscriptions live on a hidden node that no executor spins: the take loop
    # waits on all of them at once and drains each (see TakeLoop); the executor keeps the
    # services, the timers and the clock of the recorder node.
    sink = Node(f"_{node.get_name()}_topics", start_parameter_services=False, enable_rosout=False)
    batch: list[tuple] = []  # messages of the take loop's current wake-up, queued as one item

    def queue_batch() -> None:
        nonlocal batch
        if batch:
            work.put(("m", batch))
            batch = []

    takes = TakeLoop(node.context, drain_max=DRAIN_MAX, batch_period_s=BATCH_PERIOD_S, on_batch=queue_batch)

    # -- writer thread -------------------------------------------------------------------------
    errors = {"count": 0, "reported": 0}  # write errors (a full disk fails every message)

    def write_failed(what: str, exc: Exception) -> None:
        errors["count"] += 1
        state["error"] = f"{type(exc).__name__}: {exc}"
        log.error(f"{what} failed ({errors['count']} write error(s) so far): {state['error']}",
                  throttle_duration_sec=5.0)

    def handle(item: tuple) -> None:
        kind = item[0]
        try:
            if kind == "m":
                for ts, data, log_time, pub_time, seq in item[1]:
                    try:
                        writer.write(ts.name, data, log_time, pub_time, seq)
                        ts.written += 1
                    except Exception as exc:  # noqa: BLE001 - the other messages of the batch go on
                        write_failed("write", exc)
            elif kind == "topic":
                writer.add_topic(item[1])
                writer.write_metadata()
            elif kind == "split":
                item[2]["file"] = str(writer.split())
        except Exception as exc:  # noqa: BLE001 - keep recording the other messages
            write_failed({"m": "write", "topic": "adding a topic", "split": "split"}.get(kind, kind), exc)
        finally:
            if kind == "split":
                item[1].set()

    def writer_loop() -> None:
        while True:
            try:
                item = work.get(timeout=0.1)
            except queue.Empty:
                try:
                    writer.tick()
                except Exception as exc:  # noqa: BLE001 - closing an idle chunk hits the same disk
                    write_failed("chunk flush", exc)
                if stop.is_set():
                    break
                continue
            if item is None:
                break
            handle(item)
        # drain what is left (the bag is closed by the main thread afterwards)
        while True:
            try:
                item = work.get_nowait()
            except queue.Empty:
                break
            if item is not None:
                handle(item)

    wthread = threading.Thread(target=writer_loop, name="bag-writer", daemon=True)
    wthread.start()

    # -- subscriptions -------------------------------------------------------------------------
    def make_callback(ts: TopicState):
        tracker = ts.tracker

        def record(data: bytes, info: dict[str, Any]) -> None:
            # the take loop's only work per message: count, check the sequence, add to the batch
            ts.received += 1
            seq = info.get("publication_sequence_number")
            tracker.add(seq)
            if state["paused"]:
                return
            log_time = clock.now().nanoseconds if sim_time else (info.get("received_timestamp") or time.time_ns())
            batch.append((ts, data, log_time, info.get("source_timestamp") or log_time, seq or 0))

        return record

    def subscribe(ts: TopicState) -> None:
        try:
            cls = message_class(ts.type)
        except (ImportError, AttributeError, ValueError) as exc:
            if skipped.get(ts.name) is None:
                log.warning(f"not recording {ts.name}: type {ts.type} not importable ({exc})")
            skipped[ts.name] = f"type {ts.type} not importable"
            return
        adapted = qos_mod.adapted_profile(ts.profiles, depth=args.depth)
        if ts.subscription is not None:
            takes.remove(ts.subscription)
            sink.destroy_subscription(ts.subscription)
        ts.subscription = sink.create_subscription(cls, ts.name, never_called, rclpy_from_profile(adapted),
                                                   raw=True)
        takes.add(ts.subscription, make_callback(ts))
        ts.sub_reliability, ts.sub_durability = adapted["reliability"], adapted["durability"]
        log.info(f"recording {ts.name} [{ts.type}] reliability={ts.sub_reliability} durability={ts.sub_durability}")

    publisher_counts: dict[str, int] = {}
    passes = {"n": 0}

    def discover() -> None:
        # A known topic's publishers (their QoS) are looked at again when their number
        # changes, and on every FULL_DISCOVERY_EVERY-th pass: building the endpoint infos
        # of every topic at each pass was a sixth of the recorder's CPU.
        passes["n"] += 1
        full = passes["n"] % FULL_DISCOVERY_EVERY == 0
        for name, types in node.get_topic_names_and_types():
            if not selection.wants(name) or name in skipped:
                continue
            if name in topics and not full:
                count = node.count_publishers(name)
                if count == publisher_counts.get(name):
                    continue
            infos = node.get_publishers_info_by_topic(name)
            publisher_counts[name] = len(infos)
            if not infos:
                continue  # only subscribe once publishers exist: their QoS decides ours
            profiles = [profile_from_rclpy(i.qos_profile) for i in infos]
            ts = topics.get(name)
            if ts is None:
                if len(types) != 1:
                    log.warning(f"topic {name} has several types {types}: recording {types[0]}")
                try:
                    spec = TopicSpec(name, types[0], profiles)
                    from b2p2_core.bag.msgdefs import message_definition
                    message_definition(types[0])  # fails early if the .msg is not installed
                except Exception as exc:  # noqa: BLE001
                    skipped[name] = str(exc)
                    log.warning(f"not recording {name}: {exc}")
                    continue
                ts = TopicState(name, types[0], profiles, tracker=SequenceTracker(publishers=len(infos)))
                topics[name] = ts
                work.put(("topic", spec))
                subscribe(ts)
                continue
            ts.tracker.publishers = max(ts.tracker.publishers, len(infos))
            if sorted(map(str, profiles)) != sorted(map(str, ts.profiles)):
                # The bag keeps the profiles of the first discovery: readers such as rosbags
                # match a topic of metadata.yaml to its MCAP channel by them, so they must not
                # change; the later sets go to custom_data (b2p2.recorder.qos_changes).
                ts.profiles = profiles
                qos_changes.setdefault(name, []).append(profiles)
                adapted = qos_mod.adapted_profile(profiles)
                if (adapted["reliability"], adapted["durability"]) != (ts.sub_reliability, ts.sub_durability):
                    log.info(f"publishers of {name} changed: re-subscribing")
                    subscribe(ts)

    # -- status and services -------------------------------------------------------------------
    status_pub = node.create_publisher(RecorderStatus, "recorder/status", 10)
    # RecorderStatus has no error field: write errors go to /diagnostics with the status
    diag_pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)

    def publish_diagnostics() -> None:
        count, new = errors["count"], errors["count"] - errors["reported"]
        errors["reported"] = count
        st = DiagnosticStatus(name=f"{node.get_name()}: bag writer", hardware_id=str(writer.path))
        if new:
            st.level, st.message = DiagnosticStatus.ERROR, f"{new} write error(s) since the last status: {state['error']}"
        elif count:
            st.level, st.message = DiagnosticStatus.WARN, f"writing again; {count} write error(s) earlier"
        else:
            st.level, st.message = DiagnosticStatus.OK, "paused" if state["paused"] else "recording"
        st.values = [KeyValue(key="write_errors", value=str(count)), KeyValue(key="last_error", value=state["error"]),
                     KeyValue(key="current_file", value=str(writer.current_file)),
                     KeyValue(key="bytes_written", value=str(int(writer.bytes_written))),
                     KeyValue(key="paused", value=str(bool(state["paused"])).lower())]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = clock.now().to_msg()
        diag_pub.publish(arr)

    def publish_status() -> None:
        now = time.monotonic()
        msg = RecorderStatus()
        msg.header.stamp = clock.now().to_msg()
        msg.bag_path = str(writer.path)
        msg.current_file = str(writer.current_file)
        msg.paused = bool(state["paused"])
        msg.bytes_written = int(writer.bytes_written)
        for ts in topics.values():
            t0, n0 = ts.rate_mark
            if now - t0 >= 0.5:
                ts.rate = (ts.received - n0) / (now - t0) if t0 else 0.0
                ts.rate_mark = (now, ts.received)
            msg.topics.append(TopicStatistics(topic=ts.name, type=ts.type, received=ts.received, written=ts.written,
                                              lost=ts.tracker.lost, rate=float(ts.rate)))
        status_pub.publish(msg)
        publish_diagnostics()

    def on_pause(_req: Any, resp: Any) -> Any:
        resp.success, resp.message = True, "already paused" if state["paused"] else "paused"
        state["paused"] = True
        return resp

    def on_resume(_req: Any, resp: Any) -> Any:
        resp.success, resp.message = True, "recording" if state["paused"] else "already recording"
        state["paused"] = False
        return resp

    def on_split(_req: Any, resp: Any) -> Any:
        done, box = threading.Event(), {}
        work.put(("split", done, box))
        if done.wait(10.0) and "file" in box:
            resp.success, resp.message = True, box["file"]
        else:
            resp.success, resp.message = False, state["error"] or "split timed out"
        return resp

    node.create_service(Trigger, "recorder/pause", on_pause)
    node.create_service(Trigger, "recorder/resume", on_resume)
    node.create_service(Trigger, "recorder/split", on_split)
    # steady clock: with use_sim_time, discovery and status must not wait for /clock
    steady = Clock(clock_type=ClockType.STEADY_TIME)
    node.create_timer(float(discovery_interval), discover, clock=steady)
    node.create_timer(1.0 / float(status_rate), publish_status, clock=steady)

    def finish() -> None:
        """Close the bag: drain the queue, statistics into custom_data, summary, metadata.yaml."""
        takes.stop()
        sink.destroy_node()
        work.put(None)
        wthread.join(timeout=60.0)
        stats = {ts.name: {"type": ts.type, "received": ts.received, "written": ts.written, "lost": ts.tracker.lost,
                           "before_match": ts.tracker.before_match, "sequence_unavailable": ts.tracker.unavailable}
                 for ts in topics.values()}
        writer.custom_data["b2p2.recorder.lost_messages"] = json.dumps({k: v["lost"] for k, v in stats.items()})
        writer.custom_data["b2p2.recorder.statistics"] = json.dumps(stats)
        if skipped:
            writer.custom_data["b2p2.recorder.skipped_topics"] = json.dumps(skipped)
        if qos_changes:
            writer.custom_data["b2p2.recorder.qos_changes"] = json.dumps(qos_changes)
        if errors["count"]:
            writer.custom_data["b2p2.recorder.write_errors"] = json.dumps(
                {"count": errors["count"], "last": state["error"]})
        try:
            writer.close()
            log.info(f"closed {writer.path}: {sum(t.written for t in topics.values())} messages, "
                     f"lost {sum(t.tracker.lost for t in topics.values())}, write errors {errors['count']}")
        except Exception as exc:  # noqa: BLE001 - e.g. no room left for the summary
            errors["count"] += 1
            log.error(f"closing {writer.path} failed: {type(exc).__name__}: {exc} "
                      f"(the bag is torn: `bag repair` recovers the written chunks)")

    stop_on_signals(stop)
    log.info(f"bag {writer.path} ({'paused' if state['paused'] else 'recording'})")
    takes.start()
    discover()
    spin_until_stopped(node, stop, finish, period=0.1)
    return 1 if errors["count"] else 0


if __name__ == "__main__":
    sys.exit(main())
