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
from functools import partial
from typing import Any

# Importing these starts nothing: --help (node_arguments) runs without a ROS
# context; rclpy starts (init_ros) and the nodes come in main.
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from b2p2_control.bag_ros import (
    TakeLoop,
    message_class,
    profile_from_rclpy,
    rclpy_from_profile,
)
from b2p2_control.dds_teardown import exit_status
from b2p2_control.node_runtime import init_ros, node_arguments, spin_until_stopped, stop_on_signals
from b2p2_control.parameters import ParameterTable, declare_table, load_table
from b2p2_control.polled_inputs import never_called
from b2p2_core.bag import qos as qos_mod
from b2p2_core.bag.msgdefs import message_definition
from b2p2_core.bag.selection import TopicSelection
from b2p2_core.bag.sequence import SequenceTracker
from b2p2_core.bag.writer import BagWriter, TopicSpec
from b2p2_core.signal_flag import SignalFlag
from b2p2_msgs.msg import RecorderStatus, TopicStatistics

EPILOG = "Example: recorder -o /tmp/climb -e '/(imu|ir)/.*' -x '.*/status' --max-bag-duration 60"


#: messages taken from one topic per wake-up of the take loop, at most (bounds how long one topic holds it)
DRAIN_MAX = 64
PARAMETERS: ParameterTable = load_table("b2p2_control", "recorder")
#: s, the take loop wakes at most once per period (the recording depth holds far more than a period
#: of messages): one wake-up for all the messages of a period instead of one each
BATCH_PERIOD_S = 0.02
FULL_DISCOVERY_EVERY = 8     # discovery passes between two looks at every known topic's publishers


def _parser() -> argparse.ArgumentParser:
    """The recorder's command line (as `ros2 bag record`)."""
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
    return p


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



#: a work item of the writer thread: ("m", [(topic, data, log_time, pub_time, seq), ...]),
#: ("topic", TopicSpec) or ("split", done event, answer box); None ends the thread
WorkItem = tuple[Any, ...] | None


def open_writer(args: argparse.Namespace) -> BagWriter:
    """The bag writer of the command line (FileExistsError, ValueError, OSError if it cannot)."""
    output = args.output or _dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    return BagWriter(output, compression=args.compression, chunk_size=args.chunk_size,
                     chunk_interval=args.chunk_interval, max_file_size=args.max_bag_size,
                     max_file_duration=args.max_bag_duration, overwrite=args.overwrite)


class Recorder:
    """The recorder node: discovery, raw subscriptions, the take loop, the writer thread,
    status, diagnostics and services. Needs rclpy initialised; ``start`` starts taking,
    ``close`` finishes the bag."""

    def __init__(self, args: argparse.Namespace, selection: TopicSelection, writer: BagWriter) -> None:
        self.writer = writer
        self.selection = selection
        self.depth: int = args.depth
        self.node = Node("recorder")
        node = self.node
        if args.use_sim_time:
            node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])
        values = declare_table(node, PARAMETERS, read_only=False)
        for name, given in (("discovery_interval", args.discovery_interval), ("status_rate", args.status_rate)):
            if given is not None:  # the command line wins over a params file (clamped into the range)
                lo, hi = PARAMETERS[name][2]
                values[name] = min(max(given, lo), hi)
        discovery_interval, status_rate = values["discovery_interval"], values["status_rate"]
        self.log = node.get_logger()

        self.topics: dict[str, TopicState] = {}
        self.skipped: dict[str, str] = {}
        self.qos_changes: dict[str, list[list[dict[str, Any]]]] = {}
        self._publisher_counts: dict[str, int] = {}
        self._passes = 0
        self._work: queue.SimpleQueue[WorkItem] = queue.SimpleQueue()
        self.paused = bool(args.start_paused)
        self.last_error = ""
        self.write_errors = 0  # a full disk fails every message
        self._reported_errors = 0  # write_errors at the last diagnostics
        self.stop = SignalFlag()  # set by the signal handlers: no lock
        self._sim_time: bool = node.get_parameter("use_sim_time").value
        self._clock = node.get_clock()
        # The recording subscriptions live on a hidden node that no executor spins: the take loop
        # waits on all of them at once and drains each (see TakeLoop); the executor keeps the
        # services, the timers and the clock of the recorder node.
        self.sink = Node(f"_{node.get_name()}_topics", start_parameter_services=False, enable_rosout=False)
        self._batch: list[tuple[TopicState, bytes, int, int, int]] = []  # the take loop's current wake-up
        self.takes = TakeLoop(node.context, drain_max=DRAIN_MAX, batch_period_s=BATCH_PERIOD_S,
                              on_batch=self._queue_batch)

        self._writer_thread = threading.Thread(target=self._writer_loop, name="bag-writer", daemon=True)
        self._writer_thread.start()

        self._status_pub = node.create_publisher(RecorderStatus, "recorder/status", 10)
        # RecorderStatus has no error field: write errors go to /diagnostics with the status
        self._diag_pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        node.create_service(Trigger, "recorder/pause", self._on_pause)
        node.create_service(Trigger, "recorder/resume", self._on_resume)
        node.create_service(Trigger, "recorder/split", self._on_split)
        # steady clock: with use_sim_time, discovery and status must not wait for /clock
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        node.create_timer(float(discovery_interval), self.discover, clock=steady)
        node.create_timer(1.0 / float(status_rate), self.publish_status, clock=steady)

    @property
    def exit_code(self) -> int:
        """0, or 1 if any write failed."""
        return 1 if self.write_errors else 0

    def start(self) -> None:
        """Start taking messages and run the first discovery."""
        self.log.info(f"bag {self.writer.path} ({'paused' if self.paused else 'recording'})")
        self.takes.start()
        self.discover()

    # -- writer thread -------------------------------------------------------------------------
    def _queue_batch(self) -> None:
        """After each wake-up of the take loop: its messages go to the writer as one item."""
        if self._batch:
            self._work.put(("m", self._batch))
            self._batch = []

    def _write_failed(self, what: str, exc: Exception) -> None:
        self.write_errors += 1
        self.last_error = f"{type(exc).__name__}: {exc}"
        self.log.error(f"{what} failed ({self.write_errors} write error(s) so far): {self.last_error}",
                       throttle_duration_sec=5.0)

    def _handle(self, item: tuple[Any, ...]) -> None:
        """Run one work item on the writer thread."""
        kind = item[0]
        writer = self.writer
        try:
            if kind == "m":
                for ts, data, log_time, pub_time, seq in item[1]:
                    try:
                        writer.write(ts.name, data, log_time, pub_time, seq)
                        ts.written += 1
                    except Exception as exc:  # noqa: BLE001 - the other messages of the batch go on
                        self._write_failed("write", exc)
            elif kind == "topic":
                writer.add_topic(item[1])
                writer.write_metadata()
            elif kind == "split":
                item[2]["file"] = str(writer.split())
        except Exception as exc:  # noqa: BLE001 - keep recording the other messages
            self._write_failed({"m": "write", "topic": "adding a topic", "split": "split"}.get(kind, kind), exc)
        finally:
            if kind == "split":
                item[1].set()

    def _writer_loop(self) -> None:
        """The writer thread: work items until None (or stop when idle), chunk flushes when idle."""
        work = self._work
        while True:
            try:
                item = work.get(timeout=0.1)
            except queue.Empty:
                try:
                    self.writer.tick()
                except Exception as exc:  # noqa: BLE001 - closing an idle chunk hits the same disk
                    self._write_failed("chunk flush", exc)
                if self.stop.is_set():
                    break
                continue
            if item is None:
                break
            self._handle(item)
        # drain what is left (the bag is closed by the main thread afterwards)
        while True:
            try:
                item = work.get_nowait()
            except queue.Empty:
                break
            if item is not None:
                self._handle(item)

    # -- subscriptions -------------------------------------------------------------------------
    def _record(self, ts: TopicState, data: bytes, info: dict[str, Any]) -> None:
        """The take loop's only work per message: count, check the sequence, add to the batch."""
        ts.received += 1
        seq = info.get("publication_sequence_number")
        ts.tracker.add(seq)
        if self.paused:
            return
        log_time = self._clock.now().nanoseconds if self._sim_time else (info.get("received_timestamp") or time.time_ns())
        self._batch.append((ts, data, log_time, info.get("source_timestamp") or log_time, seq or 0))

    def subscribe(self, ts: TopicState) -> None:
        """(Re-)create the raw subscription of ``ts`` with the QoS its publishers offer."""
        try:
            cls = message_class(ts.type)
        except (ImportError, AttributeError, ValueError) as exc:
            if self.skipped.get(ts.name) is None:
                self.log.warning(f"not recording {ts.name}: type {ts.type} not importable ({exc})")
            self.skipped[ts.name] = f"type {ts.type} not importable"
            return
        adapted = qos_mod.adapted_profile(ts.profiles, depth=self.depth)
        if ts.subscription is not None:
            self.takes.remove(ts.subscription)
            self.sink.destroy_subscription(ts.subscription)
        ts.subscription = self.sink.create_subscription(cls, ts.name, never_called, rclpy_from_profile(adapted),
                                                        raw=True)
        self.takes.add(ts.subscription, partial(self._record, ts))
        ts.sub_reliability, ts.sub_durability = adapted["reliability"], adapted["durability"]
        self.log.info(f"recording {ts.name} [{ts.type}] reliability={ts.sub_reliability} "
                      f"durability={ts.sub_durability}")

    def discover(self) -> None:
        """One graph discovery pass: subscribe to new topics, follow publisher QoS changes."""
        # A known topic's publishers (their QoS) are looked at again when their number
        # changes, and on every FULL_DISCOVERY_EVERY-th pass: building the endpoint infos
        # of every topic at each pass was a sixth of the recorder's CPU.
        node, topics, skipped = self.node, self.topics, self.skipped
        self._passes += 1
        full = self._passes % FULL_DISCOVERY_EVERY == 0
        for name, types in node.get_topic_names_and_types():
            if not self.selection.wants(name) or name in skipped:
                continue
            if name in topics and not full:
                count = node.count_publishers(name)
                if count == self._publisher_counts.get(name):
                    continue
            infos = node.get_publishers_info_by_topic(name)
            self._publisher_counts[name] = len(infos)
            if not infos:
                continue  # only subscribe once publishers exist: their QoS decides ours
            profiles = [profile_from_rclpy(i.qos_profile) for i in infos]
            ts = topics.get(name)
            if ts is None:
                if len(types) != 1:
                    self.log.warning(f"topic {name} has several types {types}: recording {types[0]}")
                try:
                    spec = TopicSpec(name, types[0], profiles)
                    message_definition(types[0])  # fails early if the .msg is not installed
                except Exception as exc:  # noqa: BLE001
                    skipped[name] = str(exc)
                    self.log.warning(f"not recording {name}: {exc}")
                    continue
                ts = TopicState(name, types[0], profiles, tracker=SequenceTracker(publishers=len(infos)))
                topics[name] = ts
                self._work.put(("topic", spec))
                self.subscribe(ts)
                continue
            ts.tracker.publishers = max(ts.tracker.publishers, len(infos))
            if sorted(map(str, profiles)) != sorted(map(str, ts.profiles)):
                # The bag keeps the profiles of the first discovery: readers such as rosbags
                # match a topic of metadata.yaml to its MCAP channel by them, so they must not
                # change; the later sets go to custom_data (b2p2.recorder.qos_changes).
                ts.profiles = profiles
                self.qos_changes.setdefault(name, []).append(profiles)
                adapted = qos_mod.adapted_profile(profiles)
                if (adapted["reliability"], adapted["durability"]) != (ts.sub_reliability, ts.sub_durability):
                    self.log.info(f"publishers of {name} changed: re-subscribing")
                    self.subscribe(ts)

    # -- status and services -------------------------------------------------------------------
    def publish_diagnostics(self) -> None:
        """The bag writer's status on /diagnostics (write errors since the last one)."""
        writer = self.writer
        count, new = self.write_errors, self.write_errors - self._reported_errors
        self._reported_errors = count
        st = DiagnosticStatus(name=f"{self.node.get_name()}: bag writer", hardware_id=str(writer.path))
        if new:
            st.level, st.message = DiagnosticStatus.ERROR, f"{new} write error(s) since the last status: {self.last_error}"
        elif count:
            st.level, st.message = DiagnosticStatus.WARN, f"writing again; {count} write error(s) earlier"
        else:
            st.level, st.message = DiagnosticStatus.OK, "paused" if self.paused else "recording"
        st.values = [KeyValue(key="write_errors", value=str(count)), KeyValue(key="last_error", value=self.last_error),
                     KeyValue(key="current_file", value=str(writer.current_file)),
                     KeyValue(key="bytes_written", value=str(int(writer.bytes_written))),
                     KeyValue(key="paused", value=str(bool(self.paused)).lower())]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self._clock.now().to_msg()
        self._diag_pub.publish(arr)

    def publish_status(self) -> None:
        """recorder/status (per-topic counts and rates), then the diagnostics."""
        now = time.monotonic()
        writer = self.writer
        msg = RecorderStatus()
        msg.header.stamp = self._clock.now().to_msg()
        msg.bag_path = str(writer.path)
        msg.current_file = str(writer.current_file)
        msg.paused = bool(self.paused)
        msg.bytes_written = int(writer.bytes_written)
        for ts in self.topics.values():
            t0, n0 = ts.rate_mark
            if now - t0 >= 0.5:
                ts.rate = (ts.received - n0) / (now - t0) if t0 else 0.0
                ts.rate_mark = (now, ts.received)
            msg.topics.append(TopicStatistics(topic=ts.name, type=ts.type, received=ts.received, written=ts.written,
                                              lost=ts.tracker.lost, rate=float(ts.rate)))
        self._status_pub.publish(msg)
        self.publish_diagnostics()

    def _on_pause(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        resp.success, resp.message = True, "already paused" if self.paused else "paused"
        self.paused = True
        return resp

    def _on_resume(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        resp.success, resp.message = True, "recording" if self.paused else "already recording"
        self.paused = False
        return resp

    def _on_split(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        done = threading.Event()
        box: dict[str, str] = {}  # the new file, from the writer thread
        self._work.put(("split", done, box))
        if done.wait(10.0) and "file" in box:
            resp.success, resp.message = True, box["file"]
        else:
            resp.success, resp.message = False, self.last_error or "split timed out"
        return resp

    # -- finish --------------------------------------------------------------------------------
    def close(self) -> None:
        """Close the bag: drain the queue, statistics into custom_data, summary, metadata.yaml."""
        self.takes.stop()
        self.sink.destroy_node()
        self._work.put(None)
        self._writer_thread.join(timeout=60.0)
        writer, topics = self.writer, self.topics
        stats = {ts.name: {"type": ts.type, "received": ts.received, "written": ts.written, "lost": ts.tracker.lost,
                           "before_match": ts.tracker.before_match, "sequence_unavailable": ts.tracker.unavailable}
                 for ts in topics.values()}
        writer.custom_data["b2p2.recorder.lost_messages"] = json.dumps({k: v["lost"] for k, v in stats.items()})
        writer.custom_data["b2p2.recorder.statistics"] = json.dumps(stats)
        if self.skipped:
            writer.custom_data["b2p2.recorder.skipped_topics"] = json.dumps(self.skipped)
        if self.qos_changes:
            writer.custom_data["b2p2.recorder.qos_changes"] = json.dumps(self.qos_changes)
        if self.write_errors:
            writer.custom_data["b2p2.recorder.write_errors"] = json.dumps(
                {"count": self.write_errors, "last": self.last_error})
        try:
            writer.close()
            self.log.info(f"closed {writer.path}: {sum(t.written for t in topics.values())} messages, "
                          f"lost {sum(t.tracker.lost for t in topics.values())}, write errors {self.write_errors}")
        except Exception as exc:  # noqa: BLE001 - e.g. no room left for the summary
            self.write_errors += 1
            self.log.error(f"closing {writer.path} failed: {type(exc).__name__}: {exc} "
                           f"(the bag is torn: `bag repair` recovers the written chunks)")


def main(argv: list[str] | None = None) -> int:
    args, raw_argv = node_arguments("recorder", __doc__, argv, _parser(), parameters=PARAMETERS)
    # the topic selection and the bag directory are checked before rclpy starts
    selection = TopicSelection(args.topics, args.regex, args.exclude_topics, args.exclude_regex,
                               True if args.all else None, args.include_hidden_topics)
    try:
        writer = open_writer(args)
    except (FileExistsError, ValueError, OSError) as exc:
        print(f"recorder: {exc}", file=sys.stderr)
        return 2
    init_ros(raw_argv)
    recorder = Recorder(args, selection, writer)
    stop_on_signals(recorder.stop)
    recorder.start()
    spin_until_stopped(recorder.node, recorder.stop, recorder.close, period=0.1)
    return exit_status(recorder.exit_code)


if __name__ == "__main__":
    sys.exit(main())
