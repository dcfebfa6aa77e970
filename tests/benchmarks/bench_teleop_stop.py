"""Time from joystick loss / enable release / Joy silence to the zero cmd_vel.

Real processes over DDS: joy_driver reads a FIFO stand-in of /dev/input/js0 (kernel
js_event structs), teleop (Xbox mapping) publishes cmd_vel; this script plays the
joystick and subscribes to cmd_vel.

    ./b2p2 bench teleop_stop [--cycles 20]
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE.parent / "ros"))
from ros_harness import ROOT, Process, isolate_ros_environment, python_node, spinning_node, wait_for  # noqa: E402

isolate_ros_environment(random.Random(os.getpid()).randint(101, 200))
from drivers_fakes import FifoJoystick  # noqa: E402


def summary(name: str, xs: list[float]) -> None:
    xs_ms = sorted(1000 * x for x in xs)
    p95 = xs_ms[min(len(xs_ms) - 1, int(round(0.95 * (len(xs_ms) - 1))))]
    print(f"{name:<34} n={len(xs_ms):3d}  median {statistics.median(xs_ms):7.1f} ms  p95 {p95:7.1f} ms  "
          f"max {xs_ms[-1]:7.1f} ms")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=20)
    ap.add_argument("--silence-cycles", type=int, default=3)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_teleop_"))
    fifo = tmp / "js0"
    os.mkfifo(fifo)
    procs: list[Process] = []

    def start_joy() -> Process:
        p = Process(python_node("b2p2_control.nodes.joy_driver", "--ros-args", "-p", f"dev:={fifo}",
                                "-p", "reconnect_period:=0.05"), log=tmp / f"joy{len(procs)}.log")
        procs.append(p)
        return p

    joyp = start_joy()
    procs.append(Process(python_node("b2p2_control.nodes.teleop", "--ros-args", "--params-file",
                                     str(ROOT / "b2p2_control/config/teleop_xbox.yaml")), log=tmp / "teleop.log"))
    loss, release, silence = [], [], []
    try:
        from geometry_msgs.msg import Twist

        with spinning_node("bench_teleop") as (node, spin):
            tw: list[tuple[float, float]] = []
            node.create_subscription(Twist, "cmd_vel", lambda m: tw.append((time.monotonic(), m.linear.x)), 10)
            js = FifoJoystick(fifo)

            def move() -> None:
                js.axis(1, -32767)
                js.button(4, True)
                wait_for(lambda: tw and tw[-1][1] > 0.4, 20, spin, "moving")

            def zero_after(t0: float) -> float:
                wait_for(lambda: tw and tw[-1][1] == 0.0 and tw[-1][0] >= t0, 10, spin, "zero")
                return next(t for t, v in tw if t >= t0 and v == 0.0) - t0

            for _ in range(a.cycles):
                js.plug()
                move()
                tw.clear()
                loss.append(zero_after(js.unplug()))
            js.plug()
            for _ in range(a.cycles):
                move()
                tw.clear()
                t0 = time.monotonic()
                js.button(4, False)
                release.append(zero_after(t0))
            for _ in range(a.silence_cycles):
                move()
                tw.clear()
                t0 = time.monotonic()
                os.killpg(joyp.pid, signal.SIGKILL)
                silence.append(zero_after(t0))
                js.fd = -1
                joyp = start_joy()
                js.plug()
    finally:
        for p in reversed(procs):
            p.stop()
    print("teleop stop latency (joy_driver -> teleop -> cmd_vel over DDS, xbox mapping, joy_timeout 0.5 s)")
    summary("joystick loss (device closed)", loss)
    summary("enable button released", release)
    summary("Joy silence (joy_driver killed)", silence)
    return 0


if __name__ == "__main__":
    sys.exit(main())
