"""`ros2 run b2p2_control bringup`: the whole B2P2 system from one system file.

Starts every process of the chosen mode (sim, teleop, hardware) as a separate OS process,
exactly as `ros2 run PKG EXE --ros-args ...` would, with the same parameter files as the
launch files (b2p2_control/launch/b2p2.launch.py reads the same system file). Ctrl-C (or
SIGTERM) stops every process cleanly so the bag closes; if the bringup itself is killed,
its processes get SIGTERM from the kernel (PR_SET_PDEATHSIG).

DDS (b2p2_core.bringup.dds): sim and teleop on one host keep discovery on this machine
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST); hardware mode and one host alone (--hosts robot
or --hosts operator) open it to the subnet and say so. Domain: --domain-id, else
ROS_DOMAIN_ID of the environment, else one derived from the login name (1-101). A domain
where a node of this system already runs is not joined: a derived one moves to the next
free derived domain (said on start), an explicit one ends the bringup with code 2.

Exit code. The run's own failure first:
  the `until` process's code when not 0 (1 if it died from a signal),
  1  a required process died or did not become ready,
  2  --timeout reached, or a bad command line, system file or domain id (busy included);
then, for a run that did not fail by itself:
  4  a process died from a signal or did not stop on SIGINT and had to be killed,
  128 + N  interrupted by signal N (Ctrl-C: 130),
  0  the `until` process exited 0 (sim: the robot reached the top), every process stopped cleanly.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import NamedTuple

from ament_index_python.packages import get_package_prefix, get_package_share_directory

from b2p2_control.dds_probe import ProbeFailed, nodes_in_domain
from b2p2_control.node_runtime import without_ros_args
from b2p2_core.bringup.dds import DISCOVERY_RANGES, DdsScope, DomainBusy, claim_domain, dds_scope, login_name
from b2p2_core.bringup.supervisor import ProcessEnd, Supervisor, signal_name
from b2p2_core.bringup.system import (
    HOSTS,
    ProcessSpec,
    SystemSpec,
    load_system,
    parse_hosts,
    ros_arguments,
    substitute,
    taskset_prefix,
)

EXIT_FAILED = 1          # a required process died / not ready; the until process died from a signal
EXIT_TIMEOUT = 2         # --timeout, or bad input
EXIT_UNCLEAN_STOP = 4    # a process died from a signal or had to be killed


def _share(pkg: str) -> Path:
    return Path(get_package_share_directory(pkg))


def _executable(pkg: str, exe: str) -> Path:
    path = Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise FileNotFoundError(f"{pkg}/{exe}: no executable at {path}")
    return path


def joystick_present() -> bool:
    """Is there a joystick-like input device (the joy driver's own discovery)?"""
    by_id = Path("/dev/input/by-id")
    if by_id.is_dir() and any(p.name.endswith("-joystick") or "-event-joystick" in p.name for p in by_id.iterdir()):
        return True
    return any(Path("/dev/input").glob("js*"))


def default_system() -> Path:
    return _share("b2p2_control") / "config" / "system.yaml"


class Planned(NamedTuple):
    """A process to start: its spec, its command line (argv[0] the installed executable) and
    the CPUs it runs on (() = any)."""

    spec: ProcessSpec
    argv: list[str]
    cpus: tuple[int, ...]


def command_lines(system: SystemSpec, mode: str, hosts: list[str], variables: dict[str, str],
                  conditions: dict[str, bool]) -> list[Planned]:
    """Every process to start; CPU sets resolved against the CPUs this process may use."""
    available = os.sched_getaffinity(0)
    out = []
    for spec in system.select(mode, hosts, conditions):
        argv = [str(_executable(spec.package, spec.executable))]
        argv += ros_arguments(spec, system.mode_parameters.get(mode, {}), _share, variables=variables)
        out.append(Planned(spec, argv, system.cpus(spec, mode, available)))
    return out


def _parser() -> argparse.ArgumentParser:
    doc = __doc__ or ""
    parser = argparse.ArgumentParser(prog="bringup", description=doc.splitlines()[0],
                                     epilog=doc[doc.index("DDS ("):], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--mode", default="sim", help="sim (default), teleop or hardware")
    parser.add_argument("--system", type=Path, help="system file (default: share/b2p2_control/config/system.yaml)")
    parser.add_argument("--hosts", default="robot,operator",
                        help="which hosts' processes to start: robot, operator or both "
                             "(robot,operator: the default)")
    parser.add_argument("--run-dir", type=Path, help="where bags and logs go (default: bags/run_<UTC stamp>)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a system-file variable (e.g. world=curb_020)")
    parser.add_argument("--joystick", choices=["auto", "yes", "no"], default="auto",
                        help="start the joystick driver (auto: if a device is present)")
    parser.add_argument("--domain-id", type=int, metavar="N",
                        help="ROS_DOMAIN_ID of every process (default: ROS_DOMAIN_ID of the environment, "
                             "else derived from the login name, 1-101)")
    parser.add_argument("--discovery-range", type=str.upper, choices=DISCOVERY_RANGES, metavar="RANGE",
                        help="ROS_AUTOMATIC_DISCOVERY_RANGE of every process: " + ", ".join(DISCOVERY_RANGES)
                             + " (default: LOCALHOST for sim/teleop on one host, SUBNET for hardware "
                               "or one host alone)")
    parser.add_argument("--dry-run", action="store_true", help="print the command lines and exit")
    parser.add_argument("--timeout", type=float, default=0.0, help="stop everything after this many s (0: never)")
    parser.add_argument("--stop-timeout", type=float, default=10.0, metavar="S",
                        help="s a process is given to stop on SIGINT before SIGTERM, then SIGKILL (default 10)")
    return parser


def _supervise(sup: Supervisor, plan: list[Planned], stop: dict[str, int], deadline: float) -> int:
    """Start the plan, then watch it until the run ends; returns the run's own code (0: no failure)."""
    for spec, cmd, cpus in plan:
        run = sup.start(spec, cmd, cpus)
        if spec.ready_log and not sup.wait_ready(run, timeout=60.0, interrupted=lambda: bool(stop["signal"])):
            if stop["signal"]:
                return 0
            print(f"bringup: {spec.name} did not become ready; see {run.log_path}", file=sys.stderr)
            return EXIT_FAILED
        if stop["signal"]:
            return 0
    while not stop["signal"]:
        dead = sup.dead_required()
        if dead:
            end = ProcessEnd(dead[0].spec.name, dead[0].popen.returncode)
            print(f"bringup: required process {end.name} exited ({end.label()}); see {dead[0].log_path}",
                  file=sys.stderr)
            return EXIT_FAILED
        ended = [r for r in sup.running if r.spec.until and not r.alive()]
        if ended:
            rc = ended[0].popen.returncode
            print(f"bringup: {ended[0].spec.name} finished ({ProcessEnd('', rc).label()}); stopping the system",
                  flush=True)
            return rc if rc > 0 else (EXIT_FAILED if rc < 0 else 0)  # died from a signal: a failure
        if time.monotonic() > deadline:
            print("bringup: timeout reached; stopping the system", flush=True)
            return EXIT_TIMEOUT
        time.sleep(0.1)  # supervision period
    return 0


def _report_stop(ends: dict[str, ProcessEnd]) -> bool:
    """Print the summary line (and the failures); True if every process stopped cleanly."""
    print("bringup: stopped: " + ", ".join(f"{k}={e.label()}" for k, e in ends.items()), flush=True)
    problems = [e.problem() for e in ends.values() if e.failed]
    if problems:
        print("bringup: unclean stop: " + "; ".join(problems), file=sys.stderr, flush=True)
    return not problems


def _run_finally(system: SystemSpec, mode: str, variables: dict[str, str]) -> None:
    """The system file's final steps (e.g. the bag analysis); their codes do not change the run's."""
    for step in system.finally_steps:
        if mode not in step.modes:
            continue
        try:
            cmd = [str(_executable(step.package, step.executable))] + [str(substitute(a, variables)) for a in step.args]
        except (FileNotFoundError, ValueError) as exc:
            print(f"bringup: skipping {step.name}: {exc}", file=sys.stderr)
            continue
        print(f"bringup: {step.name}: {' '.join(cmd)}", flush=True)
        done = subprocess.run(cmd, check=False)
        if done.returncode != 0:  # the run's code stays the mission's; say the final step failed
            print(f"bringup: {step.name} failed (exit {done.returncode})", file=sys.stderr, flush=True)


def _say_dds(scope: DdsScope) -> None:
    """The network line (open discovery) and the notes on replaced environment values."""
    if scope.open_network:
        print(f"bringup: {scope.network_line()}", flush=True)
    for note in scope.notes:
        print(f"bringup: {note}", flush=True)


def main(argv: list[str] | None = None) -> int:
    args_in = without_ros_args(sys.argv if argv is None else ["bringup", *argv])
    parser = _parser()
    args = parser.parse_args(args_in)

    system = load_system(args.system or default_system())
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    run_dir = (args.run_dir or Path(os.environ.get("B2P2_BAGS", "bags")) / f"run_{stamp}").resolve()
    variables = {**system.variables, "run_dir": str(run_dir), "bag_dir": str(run_dir / "bag"),
                 "log_dir": str(run_dir / "logs"), "mode": args.mode}
    for item in args.set:
        k, sep, v = item.partition("=")
        if not sep:
            parser.error(f"--set needs NAME=VALUE, got {item!r}")
        variables[k] = v
    joystick = {"yes": True, "no": False}.get(args.joystick, joystick_present())
    try:
        hosts = parse_hosts(args.hosts)
    except ValueError as exc:
        parser.error(str(exc))
    try:
        plan = command_lines(system, args.mode, hosts, variables, {"joystick": joystick})
        scope = dds_scope(args.mode, hosts, HOSTS, os.environ, login_name(), system.subnet_modes,
                          domain_id=args.domain_id, discovery_range=args.discovery_range)
    except (FileNotFoundError, ValueError) as exc:
        print(f"bringup: {exc}", file=sys.stderr)
        return EXIT_TIMEOUT
    if args.dry_run:
        print(f"bringup: {scope.summary()}", file=sys.stderr)
        for spec, cmd, cpus in plan:
            pin = f"{taskset_prefix(cpus)} " if cpus else ""
            print(f"{spec.name}: {pin}{' '.join(cmd)}")
        return 0

    stop = {"signal": 0}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    ours = frozenset(p.spec.node_name for p in plan)
    discovery = scope.discovery_range
    try:
        scope, moved = claim_domain(scope, ours, lambda d: nodes_in_domain(d, discovery, looking_for=ours))
    except DomainBusy as exc:
        print(f"bringup: {exc}", file=sys.stderr)
        return EXIT_TIMEOUT
    except ProbeFailed as exc:
        if not stop["signal"]:
            print(f"bringup: {exc}", file=sys.stderr)
            return EXIT_FAILED
        moved = ""
    if moved:
        print(f"bringup: {moved}", flush=True)
    if stop["signal"]:
        print(f"bringup: interrupted by signal {stop['signal']} ({signal_name(stop['signal'])}) before the start",
              flush=True)
        return 128 + int(stop["signal"])
    run_dir.mkdir(parents=True, exist_ok=True)
    # B2P2_RUN_DIR tells every process (and tools watching them) which run it belongs to.
    sup = Supervisor(run_dir / "logs", env=scope.environment({**os.environ, "B2P2_RUN_DIR": str(run_dir)}),
                     say=lambda s: print(f"bringup: {s}", flush=True))
    print(f"bringup: mode {args.mode}, {len(plan)} processes, run dir {run_dir}, {scope.summary()}"
          f"{'' if joystick else ' (no joystick found: teleop without joy driver)'}", flush=True)
    _say_dds(scope)
    deadline = time.monotonic() + args.timeout if args.timeout > 0 else float("inf")
    code = 0
    try:
        code = _supervise(sup, plan, stop, deadline)
    finally:
        clean = _report_stop(sup.stop_all(timeout=args.stop_timeout))
    if not clean:
        code = code or EXIT_UNCLEAN_STOP
    if stop["signal"]:
        print(f"bringup: interrupted by signal {stop['signal']} ({signal_name(stop['signal'])})", flush=True)
        code = code or 128 + int(stop["signal"])
    _run_finally(system, args.mode, variables)
    return code


if __name__ == "__main__":
    sys.exit(main())
