#!/usr/bin/env python3
"""Regenerate the sample bags of bags/ with the project's own nodes (see bags/README.md).

Each sample runs the simulated robot through the real ROS graph and records it with the
recorder:

    sim (b2p2_sim, pybullet, direct_io, /clock)  --joint_states-->  tension_servo
    sim sensor-board pty --> sensor_board_driver --> imu/*, ir/*, sensor_board/status
    operator (this script)  --cmd_vel, front_part/command-->  tension_servo --actuators/command--> sim
    recorder --use-sim-time (every topic)  -> bags/samples/<name>/

The operator plays the part of the teleoperator: it drives with the command sequence of
the simulator's sanity gates (b2p2_core.sim.scripts.ScriptedClimber: front up on approach,
front down once the chassis hooked the nosing, θ = 0 while climbing, heading kept), and
sends it on the teleop topics (cmd_vel, front_part/command, source "scripted_operator").
For the last-step pair it climbs the same two-step stair twice, tensioned throughout, or
switching to relaxed mode for the last step, once the rear axle is 0.40 m from the last nosing
(θ = 0, l commanded to its lower end, which the tension servo keeps at the slackest posture
the track guides allow).

    ./b2p2 shell -c 'python bags/make_samples.py curb_teleop'
    python bags/make_samples.py all            # (with the environment sourced)

Samples: curb_teleop, last_step_tensioned, last_step_relaxed, stair_autonomous (this one
needs b2p2_control's stair_climber node).
"""

from __future__ import annotations

import argparse
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

SAMPLES = {
    # name: (world, mode, timeout s of sim time, speed m/s)
    "curb_teleop": ("curb", "tensioned", 40.0, 0.2),
    "last_step_tensioned": ("2x0.15x0.28", "tensioned", 60.0, 0.13),
    "last_step_relaxed": ("2x0.15x0.28", "relaxed_last", 60.0, 0.13),
    "stair_autonomous": ("3x0.15x0.28", "autonomous", 90.0, 0.20),
}


RELAX_BEFORE = 0.40  # m: rear axle this close (along x) to the last nosing -> relaxed mode


def _py(module: str, *args: str) -> list[str]:
    return [sys.executable, "-m", module, *args]


class Graph:
    """Child processes in their own process groups, stopped in reverse order."""

    def __init__(self, logdir: Path) -> None:
        self.logdir = logdir
        self.procs: list[tuple[str, subprocess.Popen]] = []

    def start(self, name: str, argv: list[str]) -> subprocess.Popen:
        log = open(self.logdir / f"{name}.log", "wb")  # noqa: SIM115
        p = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             start_new_session=True, env=os.environ, cwd=str(ROOT))
        self.procs.append((name, p))
        return p

    def stop(self, name: str, timeout: float = 20.0) -> int | None:
        for n, p in self.procs:
            if n == name and p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
                try:
                    return p.wait(timeout)
                except subprocess.TimeoutExpired:
                    os.killpg(p.pid, signal.SIGKILL)
                    return p.wait(5)
        return None

    def stop_all(self) -> None:
        for n, _p in reversed(self.procs):
            self.stop(n)


@dataclass
class Run:
    """One sample run: its processes, scratch directory (logs, simulator devices) and result."""

    graph: Graph
    work: Path
    bag: Path
    result: dict[str, Any] = field(default_factory=dict)


@contextmanager
def sample_run(name: str, out_dir: Path, keep_logs: bool, **result: Any) -> Iterator[Run]:
    """A run's set-up and teardown: private ROS_DOMAIN_ID, scratch directory, fresh bag
    directory; at the end (also on an error) rclpy shut down, every process stopped, the
    logs removed (or kept and named in the result) and the bag size in the result."""
    import rclpy

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ["ROS_DOMAIN_ID"] = str(random.Random(name + str(os.getpid())).randint(101, 200))
    work = Path(tempfile.mkdtemp(prefix=f"b2p2_sample_{name}_"))
    bag = out_dir / name
    if bag.exists():
        shutil.rmtree(bag)
    run = Run(Graph(work), work, bag, {"sample": name, **result})
    try:
        yield run
    finally:
        rclpy.try_shutdown()
        run.graph.stop_all()
        if not keep_logs:
            shutil.rmtree(work, ignore_errors=True)
        else:
            run.result["logs"] = str(work)
        run.result["size_bytes"] = sum(f.stat().st_size for f in bag.glob("*.mcap")) if bag.exists() else 0


def finish_run(run: Run, node: Any, truth: list, **extra: Any) -> None:
    """End of a run: 1 s more of recording, the last ground truth into the result, the
    operator node down and the recorder stopped (SIGINT: the bag is closed properly)."""
    import rclpy

    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    gt = truth[-1]
    run.result.update({"steps_climbed": int(gt.steps_climbed), "tipped_over": bool(gt.tipped_over),
                       "x": float(gt.pose.position.x), **extra})
    node.destroy_node()
    rclpy.shutdown()
    run.result["recorder_exit"] = run.graph.stop("recorder")


def run_sample(name: str, out_dir: Path, keep_logs: bool = False) -> dict:
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.parameter import Parameter

    from b2p2_core.robot import load_robot
    from b2p2_core.sim.scripts import ScriptedClimber
    from b2p2_msgs.msg import FrontPartCommand, GroundTruth

    world, mode, timeout, speed = SAMPLES[name]
    with sample_run(name, out_dir, keep_logs, world=world, mode=mode) as run:
        g, work, bag = run.graph, run.work, run.bag
        run_dir = work / "run"
        g.start("sim", _py("b2p2_sim.nodes.sim", "--world", world, "--direct-io", "--run-dir", str(run_dir),
                           "--real-time-factor", "1.0", "--ros-args", "-p", "seed:=1"))
        deadline = time.monotonic() + 60
        while not (run_dir / "sensor_board").exists():
            if time.monotonic() > deadline:
                raise RuntimeError(f"simulator did not create its devices; see {work}/sim.log")
            time.sleep(0.1)
        share = ROOT / "b2p2_control" / "config"
        g.start("sensor_board_driver", _py("b2p2_control.nodes.sensor_board_driver", "--ros-args", "--params-file",
                                           str(share / "sensor_board_driver.yaml"), "-p",
                                           f"port:={run_dir / 'sensor_board'}", "-p", "use_sim_time:=true"))
        g.start("tension_servo", _py("b2p2_control.nodes.tension_servo", "--ros-args", "--params-file",
                                     str(share / "tension_servo.yaml"), "-p", "use_sim_time:=true",
                                     "-p", "realtime_priority:=0", "-p", "executor_priority:=0"))
        if mode == "autonomous":
            g.start("stair_climber", _py("b2p2_control.nodes.stair_climber", "--ros-args", "--params-file",
                                         str(share / "stair_climber.yaml"), "-p", "use_sim_time:=true"))
        g.start("recorder", _py("b2p2_control.nodes.recorder", "-o", str(bag), "--use-sim-time",
                                "-x", "/diagnostics|/recorder/status|/clock"))  # player --clock makes /clock
        rclpy.init()
        node = rclpy.create_node("scripted_operator", parameter_overrides=[
            Parameter("use_sim_time", Parameter.Type.BOOL, True)])
        robot = load_robot()
        truth: list[GroundTruth] = []
        node.create_subscription(GroundTruth, "sim/ground_truth", lambda m: truth.append(m), 10)
        cmd_pub = node.create_publisher(Twist, "cmd_vel", 10)
        front_pub = node.create_publisher(FrontPartCommand, "front_part/command", 10)
        deadline = time.monotonic() + 60
        while not truth or cmd_pub.get_subscription_count() == 0 or node.count_subscribers("/joint_states") < 2:
            if time.monotonic() > deadline:
                raise RuntimeError(f"graph did not come up; logs in {work}")
            rclpy.spin_once(node, timeout_sec=0.1)
        time.sleep(2.0)  # let the recorder discover every topic before the robot moves
        from b2p2_core.sim.world import load_world

        w = load_world(world)
        nos = w.nosings()
        x_end = (nos[-1, 0] if len(nos) else 0.0) + 0.5
        pol = ScriptedClimber(robot, speed=speed, lateral=w.robot_start[1])
        t_start = None
        relaxed = False
        gauge = robot.track_gauge
        if mode == "autonomous":
            _autonomous(run, node, truth, timeout)
            return run.result
        while True:
            gt, t = _latest_truth(node, truth, 0.02)
            if t_start is None:
                t_start = t
            q = gt.pose.orientation
            pitch = math.asin(max(-1.0, min(1.0, 2 * (q.w * q.y - q.z * q.x))))
            yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
            x, y = gt.pose.position.x, gt.pose.position.y
            c = pol.update(-pitch, yaw, y, x, t)
            tw = Twist()
            tw.linear.x = 0.5 * (c.left + c.right)
            tw.angular.z = (c.right - c.left) / gauge
            fc = FrontPartCommand(mode=FrontPartCommand.MODE_TENSIONED, command_type=FrontPartCommand.COMMAND_POSITION,
                                  theta=float(c.theta), elongation=math.nan, source="scripted_operator")
            fc.header.stamp = node.get_clock().now().to_msg()
            # relaxed for the last step: once the front part is over the last nosing and the rear
            # axle within RELAX_BEFORE of it (in the tensioned run the last mass transfer starts
            # with the rear axle 0.27 m behind the last nosing), i.e. between the two transfers
            if mode == "relaxed_last" and len(nos) and c.phase == "climb" and x >= nos[-1, 0] - RELAX_BEFORE:
                relaxed = True
            if relaxed:
                # relaxed: θ kept at 0, l asked at its lower end; the servo keeps it in the feasible
                # band, i.e. the slackest track the guides allow (perimeter near L_min)
                fc.mode, fc.theta, fc.elongation = FrontPartCommand.MODE_RELAXED, 0.0, robot.elongation.lower
            cmd_pub.publish(tw)
            front_pub.publish(fc)
            if gt.tipped_over or x > x_end or t - t_start > timeout:
                break
        cmd_pub.publish(Twist())
        finish_run(run, node, truth, sim_time=float(t - (t_start or t)), relaxed_last_step=relaxed)
    return run.result


def _latest_truth(node: Any, truth: list, spin_timeout: float) -> tuple[Any, float]:
    """Spin once (at least until a ground-truth message came); the latest one and its stamp in s."""
    import rclpy

    rclpy.spin_once(node, timeout_sec=spin_timeout)
    while not truth:
        rclpy.spin_once(node, timeout_sec=spin_timeout)
    gt = truth[-1]
    return gt, gt.header.stamp.sec + gt.header.stamp.nanosec * 1e-9


def _autonomous(run: Run, node: Any, truth: list, timeout: float) -> None:
    """Engage the stair climber and record until DONE, a fault, a tip-over or the timeout."""
    import rclpy

    from b2p2_msgs.msg import ClimberState
    from b2p2_msgs.srv import EngageClimber

    states: list[ClimberState] = []
    node.create_subscription(ClimberState, "stair_climber/state", lambda m: states.append(m), 10)
    cli = node.create_client(EngageClimber, "stair_climber/engage")
    deadline = time.monotonic() + 60
    while not cli.service_is_ready():
        if time.monotonic() > deadline:
            raise RuntimeError(f"stair_climber/engage never came up; logs in {run.work}")
        rclpy.spin_once(node, timeout_sec=0.1)
    fut = cli.call_async(EngageClimber.Request(engage=True, source="make_samples"))
    while not fut.done():
        rclpy.spin_once(node, timeout_sec=0.05)
    run.result["engage"] = fut.result().message
    t_start = None
    while True:
        gt, t = _latest_truth(node, truth, 0.05)
        t_start = t if t_start is None else t_start
        st = states[-1].state if states else 0
        if gt.tipped_over or st in (ClimberState.STATE_DONE, ClimberState.STATE_FAULT) or t - t_start > timeout:
            break
    finish_run(run, node, truth, sim_time=float(t - t_start),
               climber_state=int(states[-1].state) if states else None,
               climber_reason=states[-1].reason if states else "")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("samples", nargs="+", help=f"sample names ({', '.join(SAMPLES)}) or 'all'")
    ap.add_argument("-o", "--output", default=str(HERE / "samples"), help="directory of the bags (default bags/samples/)")
    ap.add_argument("--keep-logs", action="store_true", help="keep the nodes' logs (printed)")
    a = ap.parse_args()
    names = list(SAMPLES) if a.samples == ["all"] else a.samples
    for n in names:
        if n not in SAMPLES:
            print(f"unknown sample {n!r}; known: {', '.join(SAMPLES)}", file=sys.stderr)
            return 2
    for n in names:
        print(run_sample(n, Path(a.output), a.keep_logs), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
