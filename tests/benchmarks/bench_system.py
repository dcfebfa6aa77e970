"""CPU and memory of the whole simulated system (the main job's graph).

Runs `bringup --mode sim` (default world: the thesis's real stair) and samples /proc for
every process of the run: CPU time (user + system) and resident memory. Prints, per
process and in total, the mean CPU load (cores) over the run and the peak RSS, plus the
outcome of the climb.

    ./b2p2 bench system [--set world=3x0.20x0.25 --set steps=3] [--set rtf=1.0]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ament_index_python.packages import get_package_prefix

TICK = os.sysconf("SC_CLK_TCK")
PAGE = os.sysconf("SC_PAGE_SIZE")


def _stat(pid: int) -> tuple[int, str, float, int] | None:
    """(ppid, name, cpu seconds, rss bytes) of a process, None if gone."""
    try:
        raw = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    name = raw[raw.index("(") + 1:raw.rindex(")")]
    f = raw[raw.rindex(")") + 2:].split()
    return int(f[1]), name, (int(f[11]) + int(f[12])) / TICK, int(f[21]) * PAGE


def _cmdname(pid: int) -> str:
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return "?"
    for a in argv:
        s = a.decode(errors="replace")
        if "/lib/b2p2_" in s:
            return s.rsplit("/", 1)[-1]
    return Path(argv[0].decode(errors="replace")).name if argv and argv[0] else "?"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="bringup variable")
    ap.add_argument("--period", type=float, default=0.5, help="sampling period, s")
    args = ap.parse_args()
    exe = Path(get_package_prefix("b2p2_control")) / "lib" / "b2p2_control" / "bringup"
    run_dir = Path(tempfile.mkdtemp(prefix="b2p2_bench_system_"))
    cmd = [str(exe), "--mode", "sim", "--run-dir", str(run_dir), "--joystick", "no"]
    for s in args.set:
        cmd += ["--set", s]
    t0 = time.monotonic()
    top = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    cpu: dict[int, float] = {}
    first: dict[int, float] = {}
    peak: dict[int, int] = {}
    names: dict[int, str] = {}
    total_rss_peak = 0
    while top.poll() is None:
        procs = {}
        for d in os.listdir("/proc"):
            if d.isdigit():
                st = _stat(int(d))
                if st:
                    procs[int(d)] = st
        members = {top.pid}
        grew = True
        while grew:
            grew = False
            for pid, (ppid, *_rest) in procs.items():
                if ppid in members and pid not in members:
                    members.add(pid)
                    grew = True
        rss_now = 0
        for pid in members:
            if pid not in procs:
                continue
            _, name, c, rss = procs[pid]
            if pid not in names:
                names[pid] = _cmdname(pid)
                first[pid] = c
            cpu[pid] = c
            peak[pid] = max(peak.get(pid, 0), rss)
            rss_now += rss
        total_rss_peak = max(total_rss_peak, rss_now)
        time.sleep(args.period)  # sampling period of the monitor
    wall = time.monotonic() - t0
    out = top.stdout.read() if top.stdout else ""
    by_name: dict[str, list[float]] = {}
    for pid, name in names.items():
        used = cpu[pid] - first[pid]
        if used < 0.05 and peak[pid] < 30e6:
            continue  # short-lived helpers (shell, re-exec wrappers)
        agg = by_name.setdefault(name, [0.0, 0.0])
        agg[0] += used
        agg[1] = max(agg[1], peak[pid] / 1e6)
    print(f"run: {' '.join(cmd[1:])}\nwall {wall:.1f} s; exit {top.returncode}")
    print(f"{'process':24s} {'mean CPU (cores)':>17s} {'peak RSS (MB)':>14s}")
    tot = 0.0
    for name, (used, rss) in sorted(by_name.items(), key=lambda kv: -kv[1][0]):
        tot += used
        print(f"{name:24s} {used / wall:17.3f} {rss:14.1f}")
    print(f"{'total':24s} {tot / wall:17.3f} {total_rss_peak / 1e6:14.1f} (sum of RSS at its peak)")
    print("climb:", next((line for line in out.splitlines() if line.startswith("steps climbed")), "?"))
    print(f"logs and bag: {run_dir}")
    return 0 if top.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
