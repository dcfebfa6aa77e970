"""CPU load of sensor_board_driver (100 frames/s) and motor_driver (4 boards at 100 Hz).

Fake devices on real ptys (tests/ros/drivers_fakes.py); the nodes as real processes.

    ./b2p2 bench drivers_cpu [--seconds 10]
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE.parent / "ros"))
from ros_harness import isolate_ros_environment  # noqa: E402

isolate_ros_environment(random.Random(os.getpid()).randint(101, 200))
from drivers_fakes import MotorBoardSim, PtyDevice, SensorBoardStreamer  # noqa: E402

from b2p2_core.protocols import sensor_board as sb  # noqa: E402

JOINTS = ["left_track_joint", "right_track_joint", "front_joint", "elongation_joint"]


def cpu_seconds(pid: int) -> float:
    tot = 0
    for t in os.listdir(f"/proc/{pid}/task"):
        f = open(f"/proc/{pid}/task/{t}/stat").read().rsplit(")", 1)[1].split()
        tot += int(f[11]) + int(f[12])
    return tot / os.sysconf("SC_CLK_TCK")


def leaf(pid: int) -> int:
    """The re-executed interpreter (ros_wheels_bootstrapper re-execs once), else pid."""
    try:
        kids = [int(x) for x in open(f"/proc/{pid}/task/{pid}/children").read().split()]
    except OSError:
        kids = []
    return kids[0] if kids else pid


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_drivers_cpu_"))
    dev = PtyDevice(tmp / "sensor_board")
    stale = {"k": 0}

    def frame() -> sb.SensorFrame:  # like the board: fresh IR every 4th frame (SHARP ~25 Hz)
        stale["k"] += 1
        return sb.SensorFrame(ir_front_mv=(1000, 1100, 1200, 1300), ir_lateral_mv=(800, 800),
                              flags=0 if stale["k"] % 4 == 0 else sb.FLAG_IR_STALE)

    st = SensorBoardStreamer(dev, frame)
    st.start()
    mdevs = [PtyDevice(tmp / f"motor_{j}") for j in JOINTS]
    sims = [MotorBoardSim(d, j) for d, j in zip(mdevs, JOINTS)]
    for s in sims:
        s.start()
    procs = [subprocess.Popen([sys.executable, "-m", "b2p2_control.nodes.sensor_board_driver", "--ros-args",
                               "-p", f"port:={dev.link}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
             subprocess.Popen([sys.executable, "-m", "b2p2_control.nodes.motor_driver", "--ros-args", "-p",
                               "ports:=[" + ",".join(str(d.link) for d in mdevs) + "]"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        time.sleep(6.0)  # start-up (imports, DDS) excluded from the measurement
        pids = [leaf(p.pid) for p in procs]
        c0 = [cpu_seconds(p) for p in pids]
        t0 = time.monotonic()
        time.sleep(a.seconds)
        dt = time.monotonic() - t0
        c1 = [cpu_seconds(p) for p in pids]
    finally:
        for p in procs:
            p.terminate()
            p.wait(10)
        st.stop()
        for s in sims:
            s.stop()
    print(f"sensor_board_driver, 100 frames/s (IR fresh at 25 Hz): {100 * (c1[0] - c0[0]) / dt:5.1f} % of one core")
    print(f"motor_driver, 4 boards x 100 Hz AT round trips (no command): {100 * (c1[1] - c0[1]) / dt:5.1f} % of one core")
    print(f"(load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
