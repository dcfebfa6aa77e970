"""Benchmark: the end of our nodes' processes, DDS participant teardown included.

Starts --nodes minimal nodes (each its own process, on node_runtime.run_node as every node of
ours), stops them all with one SIGINT each at the same moment (the bringup's stop: discovery
of the others' departure is in flight while each participant goes), --rounds times. Each node
reports how long its DDS participant's teardown took (b2p2_control.dds_teardown) and, when
that teardown passed DDS_TEARDOWN_S (taken as Fast DDS's deadlock), whether it returned
within --confirm s more (a slow teardown) or not (a true deadlock). Prints the teardown time
p50 / p99 / max, the deadlocks, late returns and the processes' exit codes. No assertion.

    ./b2p2 bench teardown                          # 6 nodes x 50 rounds
    ./b2p2 bench teardown --rounds 100 --burn 2    # with 2 cores spinning
"""

from __future__ import annotations

import argparse
import collections
import math
import os
import re
import signal
import sys
import tempfile
from pathlib import Path

import numpy as np
from burn import Burners

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_harness import Process, isolate_ros_environment, python_node, wait_for  # noqa: E402

NODE = """
import os, sys, threading, time
from rclpy.node import Node
from std_msgs.msg import String
from b2p2_control import dds_teardown, node_runtime

CONFIRM_S = float(sys.argv[1])
node_runtime.STUCK_EXIT_S = CONFIRM_S + 30.0  # the watchdog's exit must not come before the answer
_release = dds_teardown.ParticipantKeeper.release


def timed_release(self, timeout_s=None):
    t0 = time.monotonic()
    released = _release(self, timeout_s)
    print(f"teardown_ms {1000 * (time.monotonic() - t0):.1f} released {released}", flush=True)
    if not released:
        late = [t for t in threading.enumerate() if t.name == "dds-participant-teardown"]
        for t in late:
            t.join(CONFIRM_S)
        print(f"after {CONFIRM_S:g} s more: {'deadlocked' if any(t.is_alive() for t in late) else 'returned'}",
              flush=True)
    return released


dds_teardown.ParticipantKeeper.release = timed_release


class Minimal(Node):
    def __init__(self):
        super().__init__(f"teardown_bench_{os.getpid()}")
        self.pub = self.create_publisher(String, "teardown_bench", 10)
        self.create_subscription(String, "teardown_bench", lambda _m: None, 10)
        print("node up", flush=True)


sys.exit(node_runtime.run_node(Minimal, sys.argv[1:]))
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=6, help="nodes stopped together (default 6)")
    ap.add_argument("--rounds", type=int, default=50, help="stops (default 50)")
    ap.add_argument("--confirm", type=float, default=20.0,
                    help="s a teardown past DDS_TEARDOWN_S is given to return (default 20)")
    ap.add_argument("--burn", type=int, default=0, help="background processes spinning a core each")
    a = ap.parse_args()
    isolate_ros_environment(80 + os.getpid() % 10)
    tmp = Path(tempfile.mkdtemp(prefix="bench_teardown_"))
    script = tmp / "node.py"
    script.write_text(NODE)
    times: list[float] = []
    counts: collections.Counter[str] = collections.Counter()
    with Burners(a.burn) as burn:
        for r in range(a.rounds):
            procs = [Process(python_node(str(script), str(a.confirm)), log=tmp / f"r{r}_n{i}.log")
                     for i in range(a.nodes)]
            try:
                wait_for(lambda: all("node up" in p.output() for p in procs), 60.0, what="nodes up")
                for p in procs:
                    p.send_signal(signal.SIGINT)
                for p in procs:
                    try:
                        code: int | str = p.finish(timeout=a.confirm + 30.0)
                    except AssertionError:  # did not end by itself: stopped with SIGKILL
                        code = "hung"
                    out = p.output()
                    counts[f"exit {code}"] += 1
                    times += [float(m) for m in re.findall(r"teardown_ms ([\d.]+)", out)]
                    counts["deadlocked"] += out.count("more: deadlocked")
                    counts["returned late"] += out.count("more: returned")
            finally:
                for p in procs:
                    if p.alive():
                        p.stop(signal.SIGKILL)
            if (r + 1) % 10 == 0 or r + 1 == a.rounds:
                print(f"{r + 1}/{a.rounds} rounds: {sum(counts[k] for k in counts if k.startswith('exit'))} "
                      f"processes, {dict(counts)}", flush=True)
    p50, p99 = np.percentile(times, [50, 99]) if times else (math.nan, math.nan)
    print(f"participant teardown of {len(times)} processes ({a.nodes} stopped together, {a.rounds} rounds, "
          f"burn {a.burn}): p50 {p50:.1f} ms, p99 {p99:.1f} ms, max {max(times, default=math.nan):.1f} ms")
    print(f"deadlocked (still running {a.confirm:g} s after DDS_TEARDOWN_S): {counts['deadlocked']}; "
          f"returned late: {counts['returned late']}; exit codes: "
          + ", ".join(f"{k.split()[1]}: {v}" for k, v in sorted(counts.items()) if k.startswith("exit")))
    if a.burn:
        print(burn.report().summary())
    print(f"logs: {tmp}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
