"""`ros2 run b2p2_control bringup`: the whole B2P2 system from one system file.

Starts every process of the chosen mode (sim, teleop, hardware) as a separate OS process,
exactly as `ros2 run PKG EXE --ros-args ...` would, with the same parameter files as the
launch files (b2p2_control/launch/b2p2.launch.py reads the same system file). Ctrl-C (or
SIGTERM) stops every process cleanly so the bag closes; if the bringup itself is killed,
its processes get SIGTERM from the kernel (PR_SET_PDEATHSIG). Exit code: the `until`
process's (0 = mission accomplished), 1 if a required process died or a process was
killed, 2 on --timeout, 128 + N when interrupted by signal N.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from b2p2_core.bringup.supervisor import Supervisor
from b2p2_core.bringup.system import ProcessSpec, SystemSpec, load_system, parse_hosts, ros_arguments, substitute


def _share(pkg: str) -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(pkg))


def _executable(pkg: str, exe: str) -> Path:
    from ament_index_python.packages import get_package_prefix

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


def command_lines(system: SystemSpec, mode: str, hosts: list[str], variables: dict[str, str],
                  conditions: dict[str, bool]) -> list[tuple[ProcessSpec, list[str]]]:
    """(spec, argv) of every process to start, argv[0] the installed executable."""
    out = []
    for spec in system.select(mode, hosts, conditions):
        argv = [str(_executable(spec.package, spec.executable))]
        argv += ros_arguments(spec, system.mode_parameters.get(mode, {}), _share, variables=variables)
        out.append((spec, argv))
    return out


def main(argv: list[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args

    args_in = remove_ros_args(sys.argv if argv is None else ["bringup", *argv])[1:]
    parser = argparse.ArgumentParser(prog="bringup", description=__doc__.splitlines()[0])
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
    parser.add_argument("--dry-run", action="store_true", help="print the command lines and exit")
    parser.add_argument("--timeout", type=float, default=0.0, help="stop everything after this many s (0: never)")
    args = parser.parse_args(args_in)

    system = load_system(args.system or default_system())
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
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
    except (FileNotFoundError, ValueError) as exc:
        print(f"bringup: {exc}", file=sys.stderr)
        return 2
    if args.dry_run:
        for spec, cmd in plan:
            print(f"{spec.name}: {' '.join(cmd)}")
        return 0

    run_dir.mkdir(parents=True, exist_ok=True)
    # B2P2_RUN_DIR tells every process (and tools watching them) which run it belongs to.
    sup = Supervisor(run_dir / "logs", env={**os.environ, "B2P2_RUN_DIR": str(run_dir)},
                     say=lambda s: print(f"bringup: {s}", flush=True))
    stop = {"signal": 0}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    print(f"bringup: mode {args.mode}, {len(plan)} processes, run dir {run_dir}"
          f"{'' if joystick else ' (no joystick found: teleop without joy driver)'}", flush=True)
    code = 0
    deadline = time.monotonic() + args.timeout if args.timeout > 0 else float("inf")
    try:
        for spec, cmd in plan:
            run = sup.start(spec, cmd)
            if spec.ready_log and not sup.wait_ready(run, timeout=60.0, interrupted=lambda: bool(stop["signal"])):
                if stop["signal"]:
                    break
                print(f"bringup: {spec.name} did not become ready; see {run.log_path}", file=sys.stderr)
                code = 1
                break
            if stop["signal"]:
                break
        while not stop["signal"] and code == 0:
            dead = sup.dead_required()
            if dead:
                print(f"bringup: required process {dead[0].spec.name} exited ({dead[0].popen.returncode}); "
                      f"see {dead[0].log_path}", file=sys.stderr)
                code = 1
                break
            ended = [r for r in sup.running if r.spec.until and not r.alive()]
            if ended:
                rc = ended[0].popen.returncode
                code = rc if rc > 0 else (1 if rc < 0 else 0)  # killed by a signal: a failure
                print(f"bringup: {ended[0].spec.name} finished ({rc}); stopping the system", flush=True)
                break
            if time.monotonic() > deadline:
                print("bringup: timeout reached; stopping the system", flush=True)
                code = 2
                break
            time.sleep(0.1)  # supervision period
    finally:
        codes = sup.stop_all()
        print("bringup: stopped: " + ", ".join(f"{k}={v}" for k, v in codes.items()), flush=True)
    if stop["signal"]:
        print(f"bringup: interrupted by signal {stop['signal']}", flush=True)
        code = code or 128 + int(stop["signal"])
    for step in system.finally_steps:
        if args.mode not in step.modes:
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
    return code


if __name__ == "__main__":
    sys.exit(main())
