"""Benchmark of the recorder and of the bag analysis (prints figures; not a pytest test).

Recorder: one publisher process sends the topic mix below for --duration seconds
(default 60) over real DDS (Fast DDS, loopback) to the recorder node (a child process,
zstd chunks); afterwards every topic's recorded count is compared with what was sent,
and the recorder's CPU time over the publishing window is divided by the wall time
(1.0 = one full core). Analysis: ``analyze`` on the resulting MCAP against a bare read
(every message of every topic iterated, payload touched, nothing decoded).

    ./b2p2 bench bags                 # 60 s
    ./b2p2 bench bags --duration 10   # quick run

Publishers are reliable with a keep_last history of 10 s of samples (DDS repairs from it what
the transport drops when a loaded machine starves a receiver); the recorder subscribes with
its default depth (5000).

Topic mix (CDR payload sizes; aggregate ≈ 5 300 messages/s, ≈ 1.9 MB/s):
    /imu/chassis, /imu/front   sensor_msgs/Imu          1000 Hz each, 344 B
    /joint_states              sensor_msgs/JointState   1000 Hz, 196 B (4 joints)
    /ir/front_0..3, /ir/lateral_left, /ir/lateral_right  sensor_msgs/Range  300 Hz each, 52 B
    /actuators/command         b2p2_msgs/ActuatorCommand 500 Hz, 236 B (4 motors)
    /camera/image              sensor_msgs/Image         10 Hz, 100 kB (mono8 320x320)
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))

MIX = [  # topic, rate Hz, kind
    ("/imu/chassis", 1000, "imu"), ("/imu/front", 1000, "imu"), ("/joint_states", 1000, "joints"),
    *[(f"/ir/{n}", 300, "range") for n in ("front_0", "front_1", "front_2", "front_3", "lateral_left", "lateral_right")],
    ("/actuators/command", 500, "actuators"), ("/camera/image", 10, "image"),
]


def _messages():
    from sensor_msgs.msg import Image, Imu, JointState, Range

    from b2p2_msgs.msg import ActuatorCommand, MotorCommand

    js = JointState(name=["left_track_joint", "right_track_joint", "front_joint", "elongation_joint"],
                    position=[0.0, 0.0, 0.1, 0.1], velocity=[2.0, 2.0, 0.0, 0.0], effort=[])
    img = Image(height=320, width=320, encoding="mono8", step=320, data=bytes(320 * 320))
    act = ActuatorCommand(motors=[MotorCommand(name=n, mode=1, setpoint=0.1) for n in
                                  ("left_track_joint", "right_track_joint", "front_joint", "elongation_joint")])
    imu = Imu()
    imu.header.frame_id = "chassis_imu_link"
    imu.orientation.w = 1.0
    return {"imu": imu, "joints": js, "range": Range(min_range=0.03, max_range=0.8, range=0.4), "actuators": act,
            "image": img}


def publisher(duration: float, ready_file: str) -> None:
    """Child mode: publish the mix for ``duration`` s once the recorder is subscribed."""
    import rclpy
    from rclpy.qos import QoSProfile
    from rclpy.serialization import serialize_message

    rclpy.init()
    node = rclpy.create_node("bench_publisher")
    msgs = _messages()
    pubs = []
    for topic, rate, kind in MIX:
        # reliable, keep_last 10 s of samples: enough history for DDS to repair what the
        # transport drops while the (shared, loaded) machine starves a receiver
        pubs.append((node.create_publisher(type(msgs[kind]), topic, QoSProfile(depth=min(10 * rate, 10000))), rate,
                     serialize_message(msgs[kind])))
    deadline = time.monotonic() + 60
    while any(p.get_subscription_count() == 0 for p, _r, _d in pubs):
        if time.monotonic() > deadline:
            raise SystemExit("recorder never subscribed")
        rclpy.spin_once(node, timeout_sec=0.05)
    Path(ready_file).write_text("go")
    sent = [0] * len(pubs)
    t0 = time.monotonic()
    tick = 0.002  # publish in 2 ms batches, each topic on its own schedule
    k = 0
    while True:
        now = time.monotonic() - t0
        if now >= duration:
            break
        for i, (p, rate, data) in enumerate(pubs):
            due = min(int(now * rate) + 1, int(duration * rate))
            while sent[i] < due:
                p.publish(data)
                sent[i] += 1
        k += 1
        sleep = t0 + k * tick - time.monotonic()
        if sleep > 0:
            time.sleep(sleep)
    wall = time.monotonic() - t0
    print(json.dumps({"sent": {MIX[i][0]: sent[i] for i in range(len(MIX))}, "wall": wall,
                      "cpu": time.process_time(), "bytes": {MIX[i][0]: len(pubs[i][2]) for i in range(len(MIX))}}))
    sys.stdout.flush()
    time.sleep(2.0)  # let reliable retransmissions finish before the writer goes away
    node.destroy_node()
    rclpy.shutdown()


def group_cpu(pgid: int) -> float:
    """CPU seconds (user + system) of every process in a process group."""
    tck = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid:
            total += (int(fields[11]) + int(fields[12])) / tck
    return total


def bench_recorder(duration: float, out: Path) -> dict:
    from ros_harness import Process, isolate_ros_environment, python_node

    isolate_ros_environment(90 + os.getpid() % 10)
    bag = out / "bench"
    rec = Process(python_node("b2p2_control.nodes.recorder", "-o", str(bag), "-e", "/(imu|ir|joint_states|actuators|camera)/?.*",
                              "--discovery-interval", "0.1"), log=out / "recorder.log")
    ready = out / "ready"
    pub = subprocess.Popen([sys.executable, __file__, "--publisher", "--duration", str(duration),
                            "--ready-file", str(ready)], stdout=subprocess.PIPE, text=True, env=os.environ)
    while not ready.exists():
        if pub.poll() is not None:
            raise SystemExit("publisher failed")
        time.sleep(0.01)
    c0, w0 = group_cpu(rec.pid), time.monotonic()
    line = pub.stdout.readline()  # printed when publishing ends
    c1, w1 = group_cpu(rec.pid), time.monotonic()
    result = json.loads(line)
    pub.wait(timeout=30)
    time.sleep(1.0)  # the writer thread drains its queue
    rec.stop(signal.SIGINT, timeout=60)
    from b2p2_core.bag.reader import BagReader

    r = BagReader(bag)
    recorded = {t: r.topics[t].message_count if t in r.topics else 0 for t in result["sent"]}
    import yaml

    doc = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    lost_seq = json.loads(doc["custom_data"]["b2p2.recorder.lost_messages"])
    sent = sum(result["sent"].values())
    return {"bag": bag, "sent": result["sent"], "recorded": recorded, "lost_by_sequence": lost_seq,
            "missing": {t: result["sent"][t] - recorded[t] for t in recorded if result["sent"][t] != recorded[t]},
            "rate": sent / result["wall"], "bytes_per_s": sum(result["sent"][t] * result["bytes"][t] for t in recorded)
            / result["wall"], "cpu_fraction": (c1 - c0) / (w1 - w0), "publisher_cpu": result["cpu"] / result["wall"],
            "size": sum(f.stat().st_size for f in r.files), "duration": result["wall"]}


def bench_analysis(bag: Path) -> dict:
    from b2p2_core.bag.analysis import analyze
    from b2p2_core.bag.reader import BagReader

    def bare() -> float:
        t = time.perf_counter()
        n = 0
        for m in BagReader(bag).messages():
            n += len(m.data)
        return time.perf_counter() - t

    def mcap_bare() -> float:
        from mcap.reader import make_reader

        t = time.perf_counter()
        for f in BagReader(bag).files:
            with open(f, "rb") as fh:
                for _s, _c, m in make_reader(fh).iter_messages(log_time_order=True):
                    len(m.data)
        return time.perf_counter() - t

    def analysis() -> tuple[float, dict]:
        t = time.perf_counter()
        rep = analyze(bag)
        return time.perf_counter() - t, rep

    # best of three each: the machine is shared, the minimum is the least disturbed run
    bare_t = min(bare() for _ in range(3))
    mcap_t = min(mcap_bare() for _ in range(2))
    runs = [analysis() for _ in range(3)]
    an_t, report = min(runs, key=lambda r: r[0])
    return {"messages": report["messages"], "bare_read_s": bare_t, "mcap_bare_read_s": mcap_t, "analysis_s": an_t,
            "ratio": an_t / bare_t, "ratio_vs_mcap": an_t / mcap_t}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=60.0, help="publishing time, s")
    p.add_argument("--publisher", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--ready-file", default="", help=argparse.SUPPRESS)
    p.add_argument("--keep", action="store_true", help="keep the bag (prints its path)")
    a = p.parse_args()
    if a.publisher:
        publisher(a.duration, a.ready_file)
        return 0
    out = Path(tempfile.mkdtemp(prefix="bench_bags_"))
    rec = bench_recorder(a.duration, out)
    sent = sum(rec["sent"].values())
    print(f"recorder: {sent} messages sent in {rec['duration']:.1f} s = {rec['rate']:.0f} msg/s aggregate, "
          f"{rec['bytes_per_s'] / 1e6:.2f} MB/s payload")
    print(f"recorder: recorded {sum(rec['recorded'].values())}, missing {sum(rec['missing'].values())} "
          f"{rec['missing'] or ''}; lost by sequence numbers {sum(rec['lost_by_sequence'].values())}")
    print(f"recorder: CPU {rec['cpu_fraction']:.2f} core (CPU time / wall time over the window); "
          f"publisher {rec['publisher_cpu']:.2f} core; bag {rec['size'] / 1e6:.1f} MB (zstd)")
    an = bench_analysis(rec["bag"])
    print(f"analysis: {an['messages']} messages: bare read {an['bare_read_s']:.2f} s (mcap reader alone "
          f"{an['mcap_bare_read_s']:.2f} s), analyze {an['analysis_s']:.2f} s -> {an['ratio']:.2f}x the bare read "
          f"({an['ratio_vs_mcap']:.2f}x the mcap reader)")
    ok = not rec["missing"] and rec["cpu_fraction"] <= 1.0 and rec["rate"] >= 5000 and an["ratio"] <= 2.0
    print(f"targets (no loss at >= 5000 msg/s, <= 1 core, analysis <= 2x bare read): {'MET' if ok else 'NOT MET'}")
    if a.keep:
        print(f"bag: {rec['bag']}")
    else:
        import shutil

        shutil.rmtree(out, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
