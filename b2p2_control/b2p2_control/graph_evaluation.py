"""Evaluate the stair climber through the node graph: one whole sim-mode system per stair.

Each stair becomes a world (in a stairwell unless ``walls`` is off) and runs through the
bringup exactly as ``./b2p2 sim --set world=...`` runs it: the pybullet simulator, the
motor and sensor-board drivers on its pseudo-terminals, the tension servo, the stair
climber, the recorder and climb_mission, which engages the climber and judges the climb
from the simulator's ground truth. Its verdict (``mission.json``) and the bag analysis
(``analysis/report.json``: peak inclination and pitch rate) give one row of the table.
Several systems can run side by side (``jobs``), each in its own DDS domain and run dir.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import yaml
from ament_index_python.packages import get_package_share_directory

from b2p2_core.sim.world import stair_world_mapping
from b2p2_core.stairs import Stair

#: climb_mission's outcomes as the table's result column
RESULTS = {"top": "OK", "bottom": "OK", "tipped": "TIPPED", "fault": "ABORTED", "early_done": "EARLY", "timeout": "TIMEOUT",
           "no_graph": "NO_GRAPH"}


@dataclass
class GraphRun:
    """One stair through the node graph."""

    stair: Stair
    run_dir: Path
    outcome: str          # climb_mission's outcome (RESULTS keys), or "error" (no verdict)
    steps_climbed: int    # steps climbed, or descended on a stair that starts the robot at its top
    max_pitch_deg: float  # deg, peak nose-up inclination, on a descent nose-down (< 0) (bag analysis; NaN if none)
    max_rate_deg: float   # deg/s, peak |pitch rate| (bag analysis)
    time: float           # s of simulated time from engagement to the verdict
    wall: float           # s of wall time for the whole run (start-up and analysis included)
    reason: str
    exit_code: int
    max_yaw_deg: float = math.nan  # deg, largest |yaw| off the stair's axis while engaged (ground truth)
    max_offset: float = math.nan   # m, largest |lateral drift| from the start while engaged (ground truth)

    @property
    def success(self) -> bool:
        return self.outcome == ("bottom" if self.stair.start == "top" else "top")

    @property
    def tipped(self) -> bool:
        return self.outcome == "tipped"

    @property
    def result(self) -> str:
        return RESULTS.get(self.outcome, "ERROR")


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)[:48] or "stair"


def parse_parameters(items: Sequence[str]) -> dict[str, object]:
    """``NAME=VALUE`` items to a parameter mapping (VALUE read as YAML: 0.5, true, text)."""
    out: dict[str, object] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ValueError(f"a parameter is NAME=VALUE, got {item!r}")
        out[name] = yaml.safe_load(value)
    return out


def system_with(base: Path, node: str, parameters: Mapping[str, object], path: Path) -> Path:
    """A copy of the system file ``base`` whose process ``node`` gets ``parameters`` too."""
    data = yaml.safe_load(base.read_text(encoding="utf-8"))
    procs = [p for p in data.get("processes", []) if p.get("name") == node]
    if not procs:
        raise ValueError(f"no process {node!r} in {base}")
    for p in procs:
        p["parameters"] = {**(p.get("parameters") or {}), **parameters}
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def run_one(bringup: Sequence[str], stair: Stair, run_dir: Path, domain_id: int, rtf: float, timeout: float,
            seed: int, walls: bool, stop: threading.Event, start: tuple[float, float] = (0.0, 0.0),
            system: Path | None = None) -> GraphRun:
    """Run ``stair`` through a whole system (``bringup``: the command that starts the bringup;
    ``system``: its system file, default the shipped one): a climb, or a descent (the mission
    ``down``) when the stair starts the robot at its top."""
    run_dir.mkdir(parents=True, exist_ok=True)
    world = run_dir / "world.yaml"
    world.write_text(yaml.safe_dump(stair_world_mapping(stair, walls, *start), sort_keys=False), encoding="utf-8")
    cmd = [*bringup, *(["--system", str(system)] if system else []), "--mode", "sim", "--joystick", "no",
           "--run-dir", str(run_dir), "--domain-id", str(domain_id),
           "--set", f"world={world}", "--set", f"steps={len(stair.steps)}", "--set", f"rtf={float(rtf)!r}",
           "--set", f"mission_timeout={float(timeout)!r}", "--set", f"sim_seed={seed}",
           "--set", f"mission={'down' if stair.start == 'top' else 'up'}"]
    t0 = time.monotonic()
    with open(run_dir / "bringup.log", "wb") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        while proc.poll() is None:
            if stop.wait(0.2):
                proc.send_signal(signal.SIGINT)  # the bringup stops its processes cleanly
                try:
                    proc.wait(timeout=30.0)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
    wall = time.monotonic() - t0
    verdict = _read_json(run_dir / "mission.json")
    incl = _read_json(run_dir / "analysis" / "report.json").get("inclination", {})
    outcome = str(verdict.get("outcome", "error"))
    reason = str(verdict.get("message") or f"no verdict (bringup exit {proc.returncode}; see {run_dir}/bringup.log)")
    t = verdict.get("time")
    steps = verdict.get("steps_descended" if stair.start == "top" else "steps_climbed", 0)
    return GraphRun(stair, run_dir, outcome, int(steps),
                    float(incl.get("min" if stair.start == "top" else "max", math.nan)),
                    float(incl.get("max_rate", math.nan)),
                    float(t) if t is not None else math.nan, wall, reason, int(proc.returncode),
                    float(verdict.get("max_yaw_deg", math.nan)), float(verdict.get("max_offset", math.nan)))


def evaluate_graph(bringup: Sequence[str], stairs: Sequence[Stair], out_dir: Path, jobs: int = 1, rtf: float = 0.0,
                   timeout: float = 150.0, seed: int = 0, walls: bool = True, first_domain: int = 1,
                   on_done: Callable[[int, GraphRun], None] | None = None, start: tuple[float, float] = (0.0, 0.0),
                   climber: Mapping[str, object] | None = None, base_system: Path | None = None) -> list[GraphRun]:
    """Every stair through its own system, ``jobs`` at a time (DDS domains ``first_domain`` +
    job slot). ``start``: the robot's (lateral offset m, yaw rad) off the stair's axis;
    ``climber``: stair_climber parameters for these runs (on a copy of the system file
    ``base_system``, default the shipped one). ``on_done(index, run)`` is called as each one
    ends. Ctrl-C stops the running systems cleanly and raises KeyboardInterrupt."""
    stop = threading.Event()
    out_dir.mkdir(parents=True, exist_ok=True)
    system = None
    if climber:
        system = system_with(base_system or shipped_system(), "stair_climber", climber, out_dir / "system.yaml")
    slots = list(range(max(1, jobs)))
    lock = threading.Lock()
    results: list[GraphRun | None] = [None] * len(stairs)

    def work(i: int) -> None:
        if stop.is_set():
            return
        with lock:
            slot = slots.pop(0)
        try:
            run = run_one(bringup, stairs[i], out_dir / f"{i:03d}_{_slug(stairs[i].name)}",
                          first_domain + slot, rtf, timeout, seed, walls, stop, start, system)
        finally:
            with lock:
                slots.append(slot)
        results[i] = run
        if on_done is not None and not stop.is_set():
            on_done(i, run)

    pool = ThreadPoolExecutor(max_workers=max(1, jobs))
    futures = [pool.submit(work, i) for i in range(len(stairs))]
    try:
        for f in futures:
            while not f.done():
                time.sleep(0.1)
            f.result()
    except KeyboardInterrupt:
        stop.set()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return [r for r in results if r is not None]


def shipped_system() -> Path:
    """The installed system file (share/b2p2_control/config/system.yaml)."""
    return Path(get_package_share_directory("b2p2_control")) / "config" / "system.yaml"


def header() -> str:
    return (f"{'stair':<32} {'steps':>5} {'climbed':>7} {'result':>8} {'beta_max':>8} {'rate_max':>8} {'time':>6} "
            f"{'wall':>6} {'yaw_max':>7} {'drift':>6}  reason")


def row(run: GraphRun) -> str:
    return (f"{(run.stair.name or 'stair')[:32]:<32} {len(run.stair.steps):>5} {run.steps_climbed:>7} "
            f"{run.result:>8} {run.max_pitch_deg:>7.1f}° {run.max_rate_deg:>6.0f}°/s {run.time:>5.1f}s "
            f"{run.wall:>5.0f}s {run.max_yaw_deg:>6.1f}° {run.max_offset:>5.2f}m  {run.reason}")


def summary(runs: Sequence[GraphRun], wall: float) -> str:
    ok = sum(r.success for r in runs)
    n = max(1, len(runs))
    aborted = sum(r.outcome == "fault" for r in runs)
    yaws = sorted(r.max_yaw_deg for r in runs if math.isfinite(r.max_yaw_deg))
    drifts = sorted(r.max_offset for r in runs if math.isfinite(r.max_offset))
    heading = (f"; heading: max |yaw| median {yaws[len(yaws) // 2]:.1f}° (worst {yaws[-1]:.1f}°), lateral drift "
               f"median {drifts[len(drifts) // 2]:.2f} m (worst {drifts[-1]:.2f} m)") if yaws and drifts else ""
    return (f"success {ok}/{len(runs)} ({100 * ok / n:.1f} %), tip-overs {sum(r.tipped for r in runs)}, "
            f"aborted by the safety layer (stopped upright) {aborted}, wall {wall:.0f} s{heading}")
