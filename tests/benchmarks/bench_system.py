"""Reliability, CPU and memory of the whole simulated system (the main job's graph).

Runs `bringup --mode sim` (default world: the thesis's real stair) --runs times, each in a
fresh run directory, optionally with --burn background processes each spinning one core.
Per run it prints, from the run's bag (sim/ground_truth, the simulator's judge): top
reached, steps climbed / expected, tipped over, max inclination; and from the OS: wall
time, total CPU of the run's process tree (core-seconds, mean cores), peak total RSS, exit
code; for a failed run the reason (last ERROR of climb_mission.log, disengaged lines of
stair_climber.log, the bringup's complaints). The per-process table (mean CPU, peak RSS,
sampled from /proc) is printed for the first run and as a mean over the runs at the end,
then a summary with the load average seen during the runs and the machine's speed (the
CPU time of a fixed loop before each run: on a shared virtual machine the same work costs
up to about twice as much CPU from one minute to the next).

    ./b2p2 bench system                                        # one run of the default stair
    ./b2p2 bench system --runs 20 --burn 2 --set rtf=1.0 --json /tmp/sys.json
    ./b2p2 bench system --runs 2 --set world=3x0.20x0.25 --set steps=3 --burn 1
    ./b2p2 bench system --runs 10 --set mission=up_and_down --burn 1   # up, turn around, down

--hardware-timing runs the robot side as it runs on the robot: wall-clock time in every node
(use_sim_time false), no lockstep, the simulator's own topics (/clock, sim/*) not recorded;
the simulator is then only the boards behind the serial devices, free-running at rtf. The
"robot side" line sums what the robot's computer runs (the drivers, the servo, the climber,
the recorder): its hardware-mode CPU. The outcome then comes from climb_mission's log (it
judges from the simulator's ground truth as always). The processes run on the CPUs the
system file gives them in hardware mode (cpu_sets); --no-cpu-sets lets them run anywhere, to
measure what that saves.

    ./b2p2 bench system --runs 5 --hardware-timing [--no-cpu-sets]

Run directories are temporary and deleted after a run that reached the top (--keep keeps
them all); the paths of the kept ones are printed. Exit code 0 when every run reached the
top.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml
from ament_index_python.packages import get_package_prefix, get_package_share_directory
from burn import Burners, die_with_parent
from machine_speed import reference_loop_ms

TICK = os.sysconf("SC_CLK_TCK")
PAGE = os.sysconf("SC_PAGE_SIZE")
GROUND_TRUTH = "sim/ground_truth"
#: what the robot's own computer runs in hardware mode (the operator's station and the
#: simulator excluded; the planner is listed apart, it only answers requests)
ROBOT_SIDE = ("motor_driver", "sensor_board_driver", "tension_servo", "stair_climber", "recorder")


# -- /proc sampling ------------------------------------------------------------------------------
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


def _tree(root: int) -> dict[int, tuple[int, str, float, int]]:
    """Every live process descending from ``root`` (root included)."""
    procs = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            st = _stat(int(d))
            if st:
                procs[int(d)] = st
    members = {root}
    grew = True
    while grew:
        grew = False
        for pid, (ppid, *_rest) in procs.items():
            if ppid in members and pid not in members:
                members.add(pid)
                grew = True
    return {pid: procs[pid] for pid in members if pid in procs}


@dataclass
class Usage:
    """Per-process figures of one run: CPU (s, last sample) and peak RSS (bytes) by pid."""

    names: dict[int, str] = field(default_factory=dict)
    cpu: dict[int, float] = field(default_factory=dict)
    peak: dict[int, int] = field(default_factory=dict)
    total_rss_peak: int = 0
    #: the climb: (monotonic time, CPU by pid) when the mission engaged and when it ended
    climb_start: tuple[float, dict[int, float]] | None = None
    climb_end: tuple[float, dict[int, float]] | None = None

    def mark(self, run_dir: Path) -> None:
        """Snapshot the CPU when the climber is engaged and when the mission ends (from the logs)."""
        if self.climb_start is None:
            if "climber engaged" in _text(run_dir / "logs" / "climb_mission.log"):
                self.climb_start = (time.monotonic(), dict(self.cpu))
        elif self.climb_end is None and " finished (" in _text(run_dir / "bringup.out"):
            self.climb_end = (time.monotonic(), dict(self.cpu))

    def climb_by_name(self) -> dict[str, float]:
        """name -> mean CPU in cores from engagement to the end of the mission (start-up excluded)."""
        if self.climb_start is None or self.climb_end is None:
            return {}
        (t0, c0), (t1, c1) = self.climb_start, self.climb_end
        out: dict[str, float] = {}
        for pid, used in c1.items():
            name = self.names.get(pid, "?")
            out[name] = out.get(name, 0.0) + (used - c0.get(pid, used)) / max(t1 - t0, 1e-9)
        return out

    def sample(self, root: int) -> None:
        rss_now = 0
        for pid, (_ppid, _name, c, rss) in _tree(root).items():
            # a child sampled between its fork and its exec still shows the bringup's command
            # line: named again at the next sample, not counted as the bringup for good
            if pid not in self.names or (pid != root and self.names[pid] in ("?", self.names.get(root))):
                self.names[pid] = _cmdname(pid)
            self.cpu[pid] = c
            self.peak[pid] = max(self.peak.get(pid, 0), rss)
            rss_now += rss
        self.total_rss_peak = max(self.total_rss_peak, rss_now)

    def by_name(self, wall: float) -> dict[str, tuple[float, float]]:
        """name -> (mean CPU in cores over ``wall``, peak RSS in MB); short-lived helpers dropped."""
        out: dict[str, list[float]] = {}
        for pid, name in self.names.items():
            used = self.cpu[pid]
            if used < 0.05 and self.peak[pid] < 30e6:
                continue  # short-lived helpers (shell, re-exec wrappers)
            agg = out.setdefault(name, [0.0, 0.0])
            agg[0] += used / wall
            agg[1] = max(agg[1], self.peak[pid] / 1e6)
        return {k: (v[0], v[1]) for k, v in out.items()}


# -- ground truth and logs -----------------------------------------------------------------------
@dataclass
class Truth:
    """What sim/ground_truth of a bag says: steps, tip-over, inclinations (deg)."""

    messages: int = 0
    steps_climbed: int = 0
    top_reached: bool = False
    steps_descended: int = 0     # below the highest tread reached (a descent, or up then down)
    bottom_reached: bool = False
    tipped_over: bool = False
    max_inclination_deg: float = math.nan  # largest |β| (nose up > 0), base_link in odom
    max_tilt_deg: float = math.nan  # largest angle of base_link's z axis from the vertical
    error: str = ""


def read_truth(bag: Path, expected: int) -> Truth:
    """Ground truth of a run's bag; ``top_reached``: ``expected`` steps before any tip-over."""
    from b2p2_core.bag.reader import BagReader, Decoder

    t = Truth()
    try:
        reader = BagReader(bag)
    except (FileNotFoundError, OSError, ValueError) as exc:
        t.error = f"no bag: {exc}"
        return t
    topics = [n for n in reader.topics if n.lstrip("/") == GROUND_TRUTH]
    if not topics:
        t.error = f"no {GROUND_TRUTH} in the bag"
        return t
    dec = Decoder(reader)
    incl, tilt = 0.0, 0.0
    try:
        for m in reader.messages(topics):
            g = dec.decode(m)
            q = g.pose.orientation
            incl = max(incl, abs(math.asin(max(-1.0, min(1.0, 2.0 * (q.w * q.y - q.z * q.x))))))
            tilt = max(tilt, math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (q.x * q.x + q.y * q.y)))))
            t.messages += 1
            t.steps_climbed = max(t.steps_climbed, int(g.steps_climbed))
            t.steps_descended = max(t.steps_descended, int(getattr(g, "steps_descended", 0)))
            if g.tipped_over:
                t.tipped_over = True
            elif expected and g.steps_climbed >= expected and not t.tipped_over:
                t.top_reached = True
            if expected and t.steps_descended >= expected and not t.tipped_over:
                t.bottom_reached = True
    except Exception as exc:  # a torn or corrupt bag: report what was read
        t.error = f"bag read stopped: {type(exc).__name__}: {exc}"
    if t.messages:
        t.max_inclination_deg, t.max_tilt_deg = math.degrees(incl), math.degrees(tilt)
    elif not t.error:
        t.error = f"{GROUND_TRUTH} has no message"
    return t


def truth_from_mission_log(run_dir: Path, expected: int) -> Truth:
    """The outcome as climb_mission judged it live from the ground truth (its log), for runs
    whose bag does not hold the simulator's topics."""
    t = Truth()
    for line in _lines(run_dir / "logs" / "climb_mission.log"):
        text = _log_message(line)
        if text.startswith("steps climbed: "):
            t.steps_climbed = max(t.steps_climbed, int(text.split()[2].split("/")[0]))
            t.messages += 1
        elif text.startswith("steps descended: "):
            t.steps_descended = max(t.steps_descended, int(text.split()[2].split("/")[0]))
            t.messages += 1
        if "the robot reached the top" in text:  # a mission's verdict (of each leg, up and down)
            t.top_reached = not t.tipped_over and t.steps_climbed >= expected
        if "the robot reached the bottom" in text:
            t.bottom_reached = not t.tipped_over and t.steps_descended >= expected
        if text.startswith("the robot tipped over") or "then the robot tipped over" in text:
            t.tipped_over = True
    if not t.messages:
        t.error = "climb_mission logged no progress"
    return t


def _log_message(line: str) -> str:
    """The text of an rclpy log line ('[LEVEL] [stamp] [node]: text')."""
    head, sep, text = line.partition("]: ")
    return text.strip() if sep and head.startswith("[") else line.strip()


def _text(path: Path) -> str:
    try:
        return path.read_text(errors="replace")
    except OSError:
        return ""


def _lines(path: Path) -> list[str]:
    try:
        return path.read_text(errors="replace").splitlines()
    except OSError:
        return []


def failure_reasons(run_dir: Path) -> list[str]:
    """Why a run failed, from its logs: mission ERROR, climber disengagements, bringup."""
    out = []
    errors = [ln for ln in _lines(run_dir / "logs" / "climb_mission.log") if ln.startswith("[ERROR]")]
    if errors:
        out.append(f"mission: {_log_message(errors[-1])}")
    dis = [_log_message(ln) for ln in _lines(run_dir / "logs" / "stair_climber.log") if "disengaged:" in ln]
    if dis:
        out.append(f"climber: {dis[0]}" + (f" (+{len(dis) - 1} more)" if len(dis) > 1 else ""))
    for ln in _lines(run_dir / "bringup.out"):
        if any(k in ln for k in ("required process", "did not become ready", "timeout reached", "interrupted by")):
            out.append(ln.strip())
            _head, sep, log = ln.rpartition("; see ")
            last = [x for x in _lines(Path(log.strip())) if x.strip()][-1:] if sep else []
            if last:
                out.append(f"{Path(log.strip()).name}: {last[0].strip()}")
    return out


# -- one run ------------------------------------------------------------------------------------
@dataclass
class Run:
    index: int
    run_dir: str
    exit_code: int
    wall_s: float
    cpu_s: float  # user + system of the whole process tree (rusage of the bringup and its children)
    peak_rss_mb: float  # sum over the tree's processes at its peak (sampled)
    load_1min_end: float
    expected_steps: int
    truth: Truth
    reasons: list[str]
    processes: dict[str, tuple[float, float]]  # name -> (mean cores, peak RSS MB)
    climb: dict[str, float] = field(default_factory=dict)  # name -> mean cores while climbing
    kept: bool = False
    reference_ms: float = math.nan  # reference_loop_ms() just before the run
    mission: str = "up"  # the mission variable: up, down or up_and_down

    @property
    def mean_cores(self) -> float:
        return self.cpu_s / self.wall_s if self.wall_s > 0 else 0.0

    @property
    def ok(self) -> bool:
        t = self.truth
        up = t.top_reached or self.mission == "down"
        down = t.bottom_reached or self.mission == "up"
        return up and down and not t.tipped_over and self.exit_code == 0

    def line(self, n: int) -> str:
        t = self.truth
        yn = lambda b: "yes" if b else "no"  # noqa: E731
        s = (f"run {self.index + 1:>{len(str(n))}}/{n}: top {yn(t.top_reached):3s} "
             f"steps {t.steps_climbed}/{self.expected_steps}  tipped {yn(t.tipped_over):3s} "
             + (f"bottom {yn(t.bottom_reached):3s} descended {t.steps_descended}/{self.expected_steps}  "
                if self.mission != "up" else "") +
             f"max incl {t.max_inclination_deg:5.1f} deg (tilt {t.max_tilt_deg:5.1f})  "
             f"wall {self.wall_s:6.1f} s  CPU {self.cpu_s:6.1f} core-s = {self.mean_cores:4.2f} cores  "
             f"peak RSS {self.peak_rss_mb:6.0f} MB  exit {self.exit_code}  load {self.load_1min_end:.2f}  "
             f"ref {self.reference_ms:.0f} ms")
        why = ([t.error] if t.error else []) + (self.reasons if not self.ok else [])
        if why:
            s += "\n    reason: " + "\n    reason: ".join(why)
        if self.kept:
            s += f"\n    run dir kept: {self.run_dir}"
        return s


def _reap(pid: int) -> tuple[int, float] | None:
    """(exit code, CPU s of the child and its waited-for descendants) once ``pid`` has ended."""
    done, status, ru = os.wait4(pid, os.WNOHANG)
    if done == 0:
        return None
    return os.waitstatus_to_exitcode(status), ru.ru_utime + ru.ru_stime


def run_once(index: int, cmd_base: list[str], expected: int, period: float,
             hardware_timing: bool = False, mission: str = "up") -> tuple[Run, Path]:
    """One bringup in a fresh run directory, monitored until it ends."""
    run_dir = Path(tempfile.mkdtemp(prefix=f"b2p2_bench_system_{index + 1}_"))
    cmd = cmd_base[:1] + ["--run-dir", str(run_dir)] + cmd_base[1:]
    usage = Usage()
    reference = reference_loop_ms()
    t0 = time.monotonic()
    parent = os.getpid()
    with open(run_dir / "bringup.out", "w") as out:
        top = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                               preexec_fn=lambda: die_with_parent(parent, signal.SIGTERM))
    reaped = None
    try:
        while reaped is None:
            usage.sample(top.pid)
            usage.mark(run_dir)
            reaped = _reap(top.pid)
            if reaped is None:
                time.sleep(period)  # sampling period of the monitor
    except BaseException:
        _stop(top.pid)
        print(f"interrupted; run dir kept: {run_dir}", flush=True)
        raise
    wall = time.monotonic() - t0
    code, cpu = reaped
    top.returncode = code  # reaped by wait4 above
    truth = truth_from_mission_log(run_dir, expected) if hardware_timing else read_truth(run_dir / "bag", expected)
    run = Run(index, str(run_dir), code, wall, cpu, usage.total_rss_peak / 1e6, os.getloadavg()[0], expected,
              truth, failure_reasons(run_dir), usage.by_name(wall), climb=usage.climb_by_name(), reference_ms=reference,
              mission=mission)
    return run, run_dir


def _interrupt(_signum: int, _frame: object) -> None:
    """SIGTERM ends the bench like Ctrl-C: the bringup is stopped, the burners killed."""
    raise KeyboardInterrupt


def _stop(pid: int) -> None:
    """Stop an interrupted bringup: SIGINT (it stops its processes, the bag closes), then SIGKILL."""
    try:
        os.kill(pid, signal.SIGINT)
    except ProcessLookupError:
        return
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        if _reap(pid) is not None:
            return
        time.sleep(0.1)  # polling a child's exit
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)


# -- configuration and report -------------------------------------------------------------------
def system_file() -> Path:
    return Path(get_package_share_directory("b2p2_control")) / "config" / "system.yaml"


def hardware_timing_system(out_dir: Path, cpu_sets: bool = True) -> Path:
    """The shipped system file with the robot side timed as on hardware (see --hardware-timing):
    wall-clock nodes, the simulator free-running without lockstep, /clock and sim/* not recorded,
    the hardware mode's CPU sets (``cpu_sets``) or none."""
    doc = yaml.safe_load(system_file().read_text())
    doc["mode_defaults"]["sim"] = {**doc["mode_defaults"].get("sim", {}), "use_sim_time": False}
    for by_mode in (doc.get("cpu_sets") or {}).values():
        by_mode.pop("sim", None)
        if cpu_sets and "hardware" in by_mode:
            by_mode["sim"] = by_mode["hardware"]
    procs = {p["name"]: p for p in doc["processes"]}
    procs["b2p2_sim"]["parameters"]["lockstep"] = False
    procs["recorder"]["args"] = [*procs["recorder"]["args"], "--exclude-regex", "^/(clock|sim/.*)$"]
    path = out_dir / "system_hardware_timing.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def expected_steps(sets: list[str]) -> tuple[int, int | None, dict[str, str]]:
    """(steps the mission expects, steps of the world's stairs or None, the variables)."""
    from b2p2_core.bringup.system import load_system
    from b2p2_core.sim.world import load_world

    system = load_system(system_file())
    variables = dict(system.variables)
    for s in sets:
        k, sep, v = s.partition("=")
        if not sep:
            raise SystemExit(f"--set needs NAME=VALUE, got {s!r}")
        variables[k] = v
    try:
        world = load_world(variables.get("world", ""))
        stair_steps: int | None = sum(len(st.steps) for _x, st in world.stairs)
    except (ValueError, OSError):
        stair_steps = None
    steps = int(variables.get("steps", "0") or 0)
    return (steps or stair_steps or 0), stair_steps, variables


def print_table(title: str, rows: dict[str, tuple[float, float]], total: tuple[float, float],
                climb: dict[str, float] | None = None) -> None:
    """Per process: mean cores over the run, over the climb alone (engaged -> end), peak RSS."""
    climb = climb or {}
    print(title)
    print(f"  {'process':24s} {'mean CPU (cores)':>17s} {'while climbing':>15s} {'peak RSS (MB)':>14s}")
    for name, (cores, rss) in sorted(rows.items(), key=lambda kv: -kv[1][0]):
        c = climb.get(name, math.nan)
        print(f"  {name:24s} {cores:17.3f} {c:15.3f} {rss:14.1f}")
    print(f"  {'total':24s} {total[0]:17.3f} {sum(climb.values()) if climb else math.nan:15.3f} "
          f"{total[1]:14.1f} (CPU: rusage; RSS: sum at its peak)")
    robot = [n for n in ROBOT_SIDE if n in rows]
    print(f"  {'robot side':24s} {sum(rows[n][0] for n in robot):17.3f} "
          f"{sum(climb.get(n, 0.0) for n in robot) if climb else math.nan:15.3f} "
          f"{sum(rows[n][1] for n in robot):14.1f} ({', '.join(robot)})")


def mean_table(runs: list[Run]) -> dict[str, tuple[float, float]]:
    """Per process: mean over runs of its mean cores and of its peak RSS (MB)."""
    names = sorted({k for r in runs for k in r.processes})
    out = {}
    for k in names:
        vals = [r.processes.get(k, (0.0, 0.0)) for r in runs]
        out[k] = (statistics.fmean(v[0] for v in vals), statistics.fmean(v[1] for v in vals))
    return out


def _percentile(xs: list[float], q: float) -> float:
    s = sorted(xs)
    if not s:
        return math.nan
    i = (len(s) - 1) * q
    lo, hi = math.floor(i), math.ceil(i)
    return s[lo] + (s[hi] - s[lo]) * (i - lo)


def summary(runs: list[Run], load: str) -> dict[str, Any]:
    if not runs:
        print(f"\nsummary: no run completed\nload during the runs: {load}")
        return {"runs": 0}
    walls = [r.wall_s for r in runs]
    out = {
        "runs": len(runs),
        "top_reached": sum(r.truth.top_reached for r in runs),
        "bottom_reached": sum(r.truth.bottom_reached for r in runs),
        "ok": sum(r.ok for r in runs),
        "tipped_over": sum(r.truth.tipped_over for r in runs),
        "wall_p50_s": _percentile(walls, 0.5), "wall_max_s": max(walls, default=math.nan),
        "mean_cores": statistics.fmean(r.mean_cores for r in runs) if runs else math.nan,
        "peak_rss_max_mb": max((r.peak_rss_mb for r in runs), default=math.nan),
        "max_inclination_deg": max((r.truth.max_inclination_deg for r in runs
                                    if not math.isnan(r.truth.max_inclination_deg)), default=math.nan),
    }
    mission = runs[0].mission
    reached = {"up": f"top reached {out['top_reached']}/{len(runs)} (exit 0 and top: {out['ok']})",
               "down": f"bottom reached {out['bottom_reached']}/{len(runs)} (exit 0 and bottom: {out['ok']})",
               "up_and_down": f"top reached {out['top_reached']}/{len(runs)}, then the bottom "
                              f"{out['bottom_reached']}/{len(runs)} (exit 0, up and down: {out['ok']})"}.get(mission, "")
    print(f"\nsummary: mission {mission}: {reached}, "
          f"tipped over {out['tipped_over']}, wall p50 {out['wall_p50_s']:.1f} s / max {out['wall_max_s']:.1f} s, "
          f"mean {out['mean_cores']:.2f} cores, peak RSS max {out['peak_rss_max_mb']:.0f} MB, "
          f"max inclination {out['max_inclination_deg']:.1f} deg")
    refs = [r.reference_ms for r in runs]
    out["reference_ms_p50"] = _percentile(refs, 0.5)
    print(f"load during the runs: {load}")
    print(f"machine speed: reference loop {out['reference_ms_p50']:.0f} ms of CPU (p50; {min(refs):.0f}-{max(refs):.0f}, "
          "lower is faster): CPU figures scale with it")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1, help="number of runs (default 1)")
    ap.add_argument("--burn", type=int, default=0, metavar="K", help="background processes each spinning a core")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="bringup variable")
    ap.add_argument("--json", type=Path, metavar="PATH", help="write every run's figures and the summary")
    ap.add_argument("--keep", action="store_true", help="keep every run directory (default: failed runs only)")
    ap.add_argument("--period", type=float, default=0.5, help="/proc sampling period, s")
    ap.add_argument("--hardware-timing", action="store_true",
                    help="the robot side timed as on hardware: wall clock, no lockstep, simulator topics not recorded")
    ap.add_argument("--no-cpu-sets", action="store_true",
                    help="with --hardware-timing: the processes run on any CPU (not the hardware mode's cpu_sets)")
    args = ap.parse_args()
    if args.runs < 1 or args.burn < 0:
        ap.error("--runs must be >= 1 and --burn >= 0")
    expected, stair_steps, variables = expected_steps(args.set)
    exe = Path(get_package_prefix("b2p2_control")) / "lib" / "b2p2_control" / "bringup"
    cmd = [str(exe), "--mode", "sim", "--joystick", "no"]
    scratch = tempfile.TemporaryDirectory(prefix="b2p2_bench_system_")
    if args.hardware_timing:
        cmd += ["--system", str(hardware_timing_system(Path(scratch.name), cpu_sets=not args.no_cpu_sets))]
    for s in args.set:
        cmd += ["--set", s]
    cpus = ", any CPU)" if args.no_cpu_sets else ", hardware CPU sets)"
    timing = "hardware timing (wall clock, no lockstep" + cpus if args.hardware_timing else "sim timing (lockstep)"
    print(f"system bench: {args.runs} run(s), {args.burn} burner(s), world {variables.get('world')}, {timing}, "
          f"rtf {variables.get('rtf')}, expected steps {expected} (stair: {stair_steps}), "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    if stair_steps is not None and expected != stair_steps:
        print(f"warning: the mission expects {expected} steps, the world's stairs have {stair_steps}")
    print(f"run: {' '.join(cmd[1:])} --run-dir <fresh>", flush=True)
    runs: list[Run] = []
    signal.signal(signal.SIGTERM, _interrupt)
    interrupted = False
    with Burners(args.burn) as burn:
        for i in range(args.runs):
            try:
                run, run_dir = run_once(i, cmd, expected, args.period, args.hardware_timing,
                                        str(variables.get("mission", "up")))
            except KeyboardInterrupt:
                interrupted = True
                break
            run.kept = args.keep or not run.ok
            if not run.kept:
                shutil.rmtree(run_dir, ignore_errors=True)
            runs.append(run)
            print(run.line(args.runs), flush=True)
            if i == 0:
                print_table("processes of run 1:", run.processes, (run.mean_cores, run.peak_rss_mb), run.climb)
            if burn.alive() != args.burn:
                print(f"warning: only {burn.alive()} of {args.burn} burners still running", flush=True)
    load = burn.report()
    if len(runs) > 1:
        climbs = [r.climb for r in runs if r.climb]
        climb_mean = {k: statistics.fmean(c.get(k, 0.0) for c in climbs) for k in {k for c in climbs for k in c}}
        print_table(f"processes, mean over {len(runs)} runs:", mean_table(runs),
                    (statistics.fmean(r.mean_cores for r in runs), statistics.fmean(r.peak_rss_mb for r in runs)),
                    climb_mean)
    figures = summary(runs, load.summary())
    kept = [r.run_dir for r in runs if r.kept]
    if kept:
        print("run directories kept: " + " ".join(kept))
    if args.json:
        doc = {"command": cmd, "variables": variables, "expected_steps": expected, "stair_steps": stair_steps,
               "burn": load.as_dict(), "summary": figures,
               "runs": [asdict(r) | {"mean_cores": r.mean_cores, "ok": r.ok} for r in runs]}
        args.json.write_text(json.dumps(doc, indent=1))
        print(f"figures written to {args.json}")
    if interrupted:
        print(f"interrupted after {len(runs)} of {args.runs} runs")
        return 130
    return 0 if runs and all(r.ok for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
