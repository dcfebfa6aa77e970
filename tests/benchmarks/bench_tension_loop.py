"""Benchmark: regularity of the tension servo's control loop (target p99 period error <= 2 ms at 100 Hz).

Starts the real tension_servo executable (as `ros2 run` would) and measures, over
--duration seconds per scenario:
  * observer: the header stamps of actuators/command received over DDS by this script
    (stamp = time the tick started), period error |Δstamp − T|, p50 / p99 / max, and the
    number of messages missing against the elapsed time;
  * node: the loop's own statistics from /diagnostics (period error and lateness behind
    the absolute deadline).
Scenarios: idle (the servo alone), loaded (joint_plant + a load publisher process sending
front_part/command and cmd_vel at 100 Hz and a 1 kHz unrelated topic). --burn K runs every
scenario with K background processes each spinning one core (tests/benchmarks/burn.py);
--compare runs each scenario twice, without and with the K burners, and prints their
period errors side by side. Prints a table; no assertion (a script, not a test).

    ./b2p2 bench tension_loop                       # 60 s per scenario
    ./b2p2 bench tension_loop --duration 10         # quick
    ./b2p2 bench tension_loop --burn 2 --compare    # p99 without / with 2 spinning cores
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from burn import Burners

ROOT = Path(__file__).resolve().parents[2]
TARGET_P99_MS = 2.0  # period error target at 100 Hz, ms


def executable(pkg: str, exe: str) -> str:
    from ament_index_python.packages import get_package_prefix

    return str(Path(get_package_prefix(pkg)) / "lib" / pkg / exe)


def load_publisher(domain: str, stop_after: float, stop=None) -> None:
    """Child process: front_part/command + cmd_vel at 100 Hz, a 1 kHz noise topic."""
    os.environ["ROS_DOMAIN_ID"] = domain
    import rclpy
    from geometry_msgs.msg import Twist
    from sensor_msgs.msg import JointState

    from b2p2_msgs.msg import FrontPartCommand

    rclpy.init()
    node = rclpy.create_node("bench_load")
    pc = node.create_publisher(FrontPartCommand, "front_part/command", 10)
    pv = node.create_publisher(Twist, "cmd_vel", 10)
    pn = node.create_publisher(JointState, "bench/noise", 10)
    t0 = time.monotonic()
    k = [0]

    def fast() -> None:
        k[0] += 1
        t = time.monotonic() - t0
        pc.publish(FrontPartCommand(mode=FrontPartCommand.MODE_TENSIONED, theta=0.8 * math.sin(0.5 * t),
                                    elongation=math.nan, source="bench"))
        tw = Twist()
        tw.linear.x, tw.angular.z = 0.5, 0.3 * math.sin(t)
        pv.publish(tw)

    def noise() -> None:
        m = JointState()
        m.name = [f"j{i}" for i in range(8)]
        m.position = [float(i) for i in range(8)]
        pn.publish(m)

    node.create_timer(0.01, fast)
    node.create_timer(0.001, noise)
    end = time.monotonic() + stop_after
    while rclpy.ok() and time.monotonic() < end and not (stop is not None and stop.is_set()):
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()


def stats(errors: np.ndarray) -> str:
    if errors.size == 0:
        return "n/a"
    return (f"p50 {np.percentile(errors, 50) * 1e3:7.3f} ms  p99 {np.percentile(errors, 99) * 1e3:7.3f} ms  "
            f"max {errors.max() * 1e3:7.3f} ms")


def run_scenario(name: str, args: argparse.Namespace, domain: str, burn: int) -> dict:
    """One scenario with ``burn`` spinning processes started before the servo and killed after."""
    with Burners(burn) as burners:
        r = _measure(name, args, domain)
    r["burn"] = burn
    r["load"] = burners.report()
    return r


def _measure(name: str, args: argparse.Namespace, domain: str) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from b2p2_msgs.msg import ActuatorCommand

    env = {**os.environ, "ROS_DOMAIN_ID": domain, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    procs: list[subprocess.Popen] = []
    stop_event = None
    children: list[mp.Process] = []
    total = args.duration + args.warmup + 5.0
    servo_argv = [executable("b2p2_control", "tension_servo"), "--ros-args",
                  "--params-file", str(ROOT / "b2p2_control" / "config" / "tension_servo.yaml"),
                  "-p", f"rate_hz:={args.rate}", "-p", f"loop:={args.loop}",
                  "-p", f"realtime_priority:={args.realtime_priority}",
                  "-p", f"executor_priority:={args.executor_priority}", "-p", "diagnostics_period:=1.0"]
    procs.append(subprocess.Popen(servo_argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  start_new_session=True))
    if name == "loaded":
        procs.append(subprocess.Popen([executable("b2p2_control", "joint_plant")], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        ctx = mp.get_context("spawn")
        stop_event = ctx.Event()
        children.append(ctx.Process(target=load_publisher, args=(domain, total, stop_event), daemon=True))
        for c in children:
            c.start()

    ctx_ros = rclpy.Context()
    rclpy.init(context=ctx_ros, domain_id=int(domain))
    node = rclpy.create_node("bench_tension_loop", context=ctx_ros)
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ctx_ros)
    ex.add_node(node)
    stamps: list[float] = []
    diags: list = []
    recording = [False]

    def on_cmd(m) -> None:
        if recording[0]:
            stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)

    node.create_subscription(ActuatorCommand, "actuators/command", on_cmd, 1000)
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diags.append(m), 10)
    try:
        t_start = time.monotonic()
        while time.monotonic() - t_start < args.warmup:
            ex.spin_once(timeout_sec=0.05)
        recording[0] = True
        t0 = time.monotonic()
        while time.monotonic() - t0 < args.duration:
            ex.spin_once(timeout_sec=0.05)
        recording[0] = False
        elapsed = time.monotonic() - t0
        # one more diagnostics message after the window
        n_diag = len(diags)
        t_end = time.monotonic()
        while len(diags) == n_diag and time.monotonic() - t_end < 3.0:
            ex.spin_once(timeout_sec=0.05)
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx_ros)
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        if stop_event is not None:
            stop_event.set()
        for c in children:
            c.join(5)
            if c.is_alive():
                c.terminate()

    period = 1.0 / args.rate
    st = np.array(stamps)
    err = np.abs(np.diff(st) - period) if st.size > 1 else np.zeros(0)
    node_stats: dict[str, str] = {}
    for arr in reversed(diags):
        for s in arr.status:
            if s.name == "tension_servo: control loop":
                node_stats = {kv.key: kv.value for kv in s.values}
                break
        if node_stats:
            break
    expected = int(round(elapsed * args.rate))
    return {"name": name, "received": int(st.size), "expected": expected, "err": err, "node": node_stats}


def p99_ms(err: np.ndarray) -> float:
    """99th percentile of the observer's period error, ms (nan without data)."""
    return float(np.percentile(err, 99) * 1e3) if err.size else math.nan


def met(err: np.ndarray) -> bool:
    return bool(err.size) and p99_ms(err) <= TARGET_P99_MS


def report(r: dict) -> None:
    """The figures of one scenario run."""
    n = r["node"]
    print(f"\n[{r['name']}, {r['burn']} burner(s)] actuators/command received {r['received']} / "
          f"expected {r['expected']}")
    print(f"  observer (header stamps) period error: {stats(r['err'])}")
    if n:
        def ms(key: str) -> str:
            return f"{float(n[key]) * 1e3:.3f}" if key in n else "n/a"

        print(f"  node loop period error: p50 {ms('period_error_p50')} ms  p99 {ms('period_error_p99')} ms  "
              f"max {ms('period_error_max')} ms; lateness p99 {ms('lateness_p99')} ms, "
              f"overruns {n.get('overruns', '?')}, ticks > 2 ms late {n.get('late_events', '?')}, longest tick body "
              f"{ms('body_max')} ms; scheduler {n.get('scheduler', '?')}, "
              f"executor {n.get('executor_scheduler', '?')}")
    else:
        print("  node loop statistics: no /diagnostics received")
    print(f"  target p99 <= {TARGET_P99_MS:g} ms: {'MET' if met(r['err']) else 'NOT MET'}")
    print(f"  {r['load'].summary()}")


def side_by_side(results: list[dict]) -> None:
    """p99 period error of each scenario, one column per burner count (observer; node in brackets)."""
    def cell(r: dict | None) -> str:
        if r is None:
            return "-"
        node = r["node"].get("period_error_p99")
        node_s = f" ({float(node) * 1e3:.3f})" if node is not None else ""
        return f"{p99_ms(r['err']):.3f}{node_s} {'MET' if met(r['err']) else 'NOT MET'}"

    by = {(r["name"], r["burn"]): r for r in results}
    names = list(dict.fromkeys(r["name"] for r in results))
    burns = list(dict.fromkeys(r["burn"] for r in results))
    head = ("scenario", *(f"{b} burner(s)" if b else "no burner" for b in burns))
    rows = [(n, *(cell(by.get((n, b))) for b in burns)) for n in names]
    w = [max(len(x[i]) for x in [head, *rows]) for i in range(len(head))]
    print(f"\nperiod error p99, ms (observer; node's own in brackets); target <= {TARGET_P99_MS:g} ms:")
    for row in [head, *rows]:
        print("  " + "  ".join(c.ljust(w[i]) for i, c in enumerate(row)))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=60.0, help="seconds measured per scenario (default 60)")
    p.add_argument("--warmup", type=float, default=3.0, help="seconds before measuring (default 3)")
    p.add_argument("--rate", type=float, default=100.0, help="loop rate, Hz (default 100)")
    p.add_argument("--scenarios", default="idle,loaded", help="comma list of idle, loaded")
    p.add_argument("--loop", choices=["thread", "timer"], default="thread", help="servo loop implementation")
    p.add_argument("--realtime-priority", type=int, default=20, help="loop thread SCHED_FIFO priority (0: none)")
    p.add_argument("--executor-priority", type=int, default=10, help="executor thread SCHED_FIFO priority (0: none)")
    p.add_argument("--burn", type=int, default=0, metavar="K",
                   help="background processes each spinning one core, in every scenario (default 0)")
    p.add_argument("--compare", action="store_true",
                   help="run each scenario without and with the --burn burners; print both side by side")
    args = p.parse_args()
    if args.burn < 0 or (args.compare and args.burn < 1):
        p.error("--burn must be >= 0, and >= 1 with --compare")

    domain = str(100 + os.getpid() % 100)
    burns = [0, args.burn] if args.compare else [args.burn]
    print(f"tension loop benchmark: {args.rate:.0f} Hz, {args.duration:.0f} s per scenario, loop={args.loop}, "
          f"rt={args.realtime_priority}/{args.executor_priority}, burners {' then '.join(map(str, burns))}, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}, domain {domain}")
    results = []
    for name in [s.strip() for s in args.scenarios.split(",") if s.strip()]:
        for burn in burns:
            r = run_scenario(name, args, domain, burn)
            report(r)
            results.append(r)
    side_by_side(results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
