#!/usr/bin/env python3
"""The planner as a user meets it: the real `planner` node, queried over DDS through `plan_path`.

1. Paving through the service, cold: from the node's start (empty cache directory) to the first
   answer of the configuration (`precompute`): the paving, its adjacency and the cache write,
   in the node's background worker.
2. Queries between arbitrary points, two sets (``--points``): *feasible*, postures drawn uniformly
   over the joint domain and kept where the rigorous point test proves them feasible (most lie
   outside the inner boxes: the service joins them by certified segments); *inner*, points drawn
   uniformly over the service's own inner boxes (a box by volume, a point in it; not centres).
   For each: the share planned (completeness), the round trip of every answer (request sent ->
   response received) and the service's own `planning_time`, p50 / p99, per answer code; idle,
   then with ``--burn K`` background processes each spinning a core (the same queries, same run).
3. The floor of each round trip, in the same run: a replay server (`plan_replay_server.py`, an
   events executor like the node) answers the same requests with the planner's own responses,
   so its round trip is the cost of DDS, rclpy and those trajectories, without planning; the
   bench prints planner / replay ratios and the waypoint counts. Then the same replay *paced*:
   each answer after spinning for the planner's own `planning_time` of that query in that round
   (a replay server per round and condition, of that round's answers), which is
   what the machine adds around that much work (a caller and a DDS thread that slept through it
   wake up late on this virtual machine): the planner's round trip minus the paced one is what
   the planner costs beyond its `planning_time`.
4. The machine's speed before the queries (``machine_speed.reference_loop_ms``: the CPU time of
   a fixed loop), since a shared virtual machine's cores run up to 2x slower from one minute to
   the next: latencies of two runs compare only beside it.

Usage: ./b2p2 bench planning_service [--robot thesis_2stage --queries 300 --points both --burn 1 --seed 1
                                     --smooth --rounds 1]
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from burn import Burners, die_with_parent  # noqa: E402
from machine_speed import reference_loop_ms  # noqa: E402
from ros_harness import installed_executable, isolate_ros_environment  # noqa: E402


def _queries(paving, n: int, seed: int, points: str) -> list[tuple[list[float], list[float]]]:
    """n (start, goal) pairs of points proven feasible, in the robot's joint units: uniform over
    the domain's feasible postures (``points="feasible"``) or over the inner set (a box drawn by
    its volume, a point drawn uniformly in it)."""
    from b2p2_core.planning.envelopes import compile_model
    from b2p2_core.planning.inclusion import Evaluator

    rng = np.random.default_rng(seed)
    cfg = paving.config
    if points == "feasible":
        ev = Evaluator(compile_model(cfg.n_wheels, bool(paving.stats.get("forbid_crossing", False))), cfg.base_length)
        q = np.zeros((0, cfg.dim))
        while len(q) < 2 * n:
            x = cfg.lo + (cfg.hi - cfg.lo) * rng.random((4096, cfg.dim))
            inner, _, _ = ev.classify(x, x, cfg.track_min, cfg.track_max)
            q = np.concatenate([q, x[inner]])
        q = q[:2 * n]
    else:
        vol = np.prod(paving.hi - paving.lo, axis=1)
        k = rng.choice(len(vol), size=2 * n, p=vol / vol.sum())
        q = paving.lo[k] + (paving.hi[k] - paving.lo[k]) * rng.random((2 * n, paving.lo.shape[1]))
    pts = np.asarray(cfg.to_joint(q))
    return [(list(map(float, pts[2 * i])), list(map(float, pts[2 * i + 1]))) for i in range(n)]


def _ask(executor, cli, name: str, start, goal, smooth: bool, timeout: float = 30.0):
    from b2p2_msgs.srv import PlanPath

    req = PlanPath.Request()
    req.robot.name, req.start, req.goal, req.smooth = name, start, goal, smooth
    t0 = time.perf_counter()
    fut = cli.call_async(req)
    executor.spin_until_future_complete(fut, timeout_sec=timeout)
    return fut.result(), time.perf_counter() - t0


def _round(executor, cli, name: str, queries, smooth: bool, record: dict | None = None
           ) -> dict[str, list[tuple[float, ...]]]:
    """Answers by code: (round trip, planning_time, waypoints) each; ``record`` keeps the serialised
    responses."""
    from rclpy.serialization import serialize_message

    from b2p2_msgs.srv import PlanPath

    codes = {v: k for k, v in vars(PlanPath.Response).items() if k.isupper() and isinstance(v, int)}
    out: dict[str, list[tuple[float, float]]] = {}
    for start, goal in queries:
        res, rtt = _ask(executor, cli, name, start, goal, smooth)
        code = "NO_REPLY" if res is None else codes.get(res.error_code, str(res.error_code))
        out.setdefault(code, []).append((rtt, res.planning_time if res is not None else float("nan"),
                                         len(res.trajectory.points) if res is not None else 0))
        if record is not None and res is not None:
            record[tuple(start), tuple(goal)] = serialize_message(res)
    return out


def _floor(executor, cli, name: str, queries, smooth: bool) -> NDArray[np.float64]:
    """Round trips (s) of the replay server: the same requests, the same responses, no planning."""
    rtt, missed = [], 0
    for start, goal in queries:
        res, t = _ask(executor, cli, name, start, goal, smooth)
        rtt.append(t)
        missed += res is None or not res.trajectory.points
    if missed:
        print(f"  replay: {missed} of {len(queries)} answers came back empty (no recorded trajectory for them)")
    return np.array(rtt)


def _print_floor(rtt: NDArray[np.float64], paced: NDArray[np.float64], answers: dict[str, list[tuple[float, ...]]]
                 ) -> None:
    rows = [r for v in answers.values() for r in v]
    planned = np.array([r[0] for r in rows])
    points = np.array([r[2] for r in rows])
    p50, p99 = np.percentile(rtt, 50), np.percentile(rtt, 99)
    print(f"  {'replay (floor)':<22} round trip p50 {p50 * 1e3:7.2f} ms  p99 {p99 * 1e3:7.2f} ms   planner / replay: "
          f"p50 x{np.percentile(planned, 50) / p50:.2f}, p99 x{np.percentile(planned, 99) / p99:.2f}; "
          f"waypoints p50 {np.percentile(points, 50):.0f}, max {points.max()}")
    q50, q99 = np.percentile(paced, 50), np.percentile(paced, 99)
    print(f"  {'replay paced':<22} round trip p50 {q50 * 1e3:7.2f} ms  p99 {q99 * 1e3:7.2f} ms   (the same answers after "
          f"spinning for their planning_time: planner - paced p50 {(_p50(answers) - q50) * 1e3:+.2f} ms)")


def _p50(answers: dict[str, list[tuple[float, ...]]]) -> float:
    """Median round trip (s) of every answer of a round."""
    return float(np.percentile([r[0] for v in answers.values() for r in v], 50))


def _print(label: str, answers: dict[str, list[tuple[float, ...]]]) -> None:
    total = sum(len(v) for v in answers.values())
    counts = Counter({k: len(v) for k, v in answers.items()})
    print(f"{label}: {total} queries, {100.0 * counts['OK'] / max(total, 1):.1f} % planned: "
          + ", ".join(f"{k} {n}" for k, n in counts.most_common()))
    for code, rows in [("all", [r for v in answers.values() for r in v]), *sorted(answers.items())]:
        rtt = np.array([r[0] for r in rows]) * 1e3
        own = np.array([r[1] for r in rows]) * 1e3
        print(f"  {code:<22} round trip p50 {np.percentile(rtt, 50):7.2f} ms  p99 {np.percentile(rtt, 99):7.2f} ms"
              f"   planning_time p50 {np.nanpercentile(own, 50):7.2f} ms  p99 {np.nanpercentile(own, 99):7.2f} ms")


@contextlib.contextmanager
def _replay_server(node, record: dict, directory: Path, prefix: str, parent: int):
    """The replay server (``plan_replay_server.py``) of the responses ``record``, its services under
    ``prefix`` (a new one each time: no client meets a stopped server), while the block runs:
    yields the clients of its instant and paced services."""
    from b2p2_msgs.srv import PlanPath

    replay_file = directory / f"{prefix}.pickle"
    replay_file.write_bytes(pickle.dumps(record))
    proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name("plan_replay_server.py")), str(replay_file),
                             prefix], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            preexec_fn=lambda: die_with_parent(parent))
    clients = (node.create_client(PlanPath, f"{prefix}/plan_path"), node.create_client(PlanPath, f"{prefix}_paced/plan_path"))
    try:
        if not all(c.wait_for_service(timeout_sec=30.0) for c in clients):
            raise RuntimeError("replay server never came up")
        yield clients
    finally:
        for c in clients:
            node.destroy_client(c)
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", default="thesis_2stage", help="named configuration (config/robots.yaml)")
    ap.add_argument("--queries", type=int, default=300)
    ap.add_argument("--points", choices=("feasible", "inner", "both"), default="both",
                    help="query set: feasible postures of the domain, points of the inner boxes, or both")
    ap.add_argument("--burn", type=int, default=1, metavar="K", help="background processes of the loaded round")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=1, metavar="R",
                    help="repeat the idle and loaded rounds R times on the same node (the host's speed moves "
                         "from one minute to the next), then print each set's p50 over the rounds")
    ap.add_argument("--smooth", action="store_true",
                    help="ask for smoothed paths (certified shortcuts), as the robot's posture movers do")
    ap.add_argument("--domain", type=int, default=int(os.environ.get("B2P2_BENCH_DOMAIN", "87")))
    args = ap.parse_args(argv)
    isolate_ros_environment(args.domain)
    import rclpy
    from rclpy.experimental import EventsExecutor

    from b2p2_core.planning.configs import load_robot_configs
    from b2p2_core.planning.paving import cache_path, cached_pave
    from b2p2_msgs.srv import PlanPath

    cfg, eps = load_robot_configs()[args.robot]
    cache = tempfile.mkdtemp(prefix="b2p2_bench_planner_")
    parent = os.getpid()
    t_start = time.perf_counter()
    proc = subprocess.Popen([installed_executable("b2p2_planning", "planner"), "--ros-args", "-p",
                             f"precompute:={args.robot}", "-p", f"cache_dir:={cache}", "-p", "paving_wait:=0.0"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            preexec_fn=lambda: die_with_parent(parent))
    rclpy.init()
    node = rclpy.create_node("bench_planning_service")
    executor = EventsExecutor()  # as our nodes (b2p2_control.node_runtime): a Python executor adds ~4 ms a call
    executor.add_node(node)
    try:
        cli = node.create_client(PlanPath, "plan_path")
        if not cli.wait_for_service(timeout_sec=60.0):
            print("planner: plan_path never came up", file=sys.stderr)
            return 1
        up = time.perf_counter() - t_start
        start = goal = [float(v) for v in cfg.to_joint(0.5 * (cfg.lo + cfg.hi))]
        while True:  # the first answer that is not PAVING_IN_PROGRESS: the paving is in
            res, _ = _ask(executor, cli, args.robot, start, goal, args.smooth)
            if res is not None and res.error_code != PlanPath.Response.PAVING_IN_PROGRESS:
                break
            time.sleep(0.05)
        paved = time.perf_counter() - t_start
        print(f"planner {args.robot} (epsilon {eps}): service up {up:.2f} s after start, paving answered "
              f"{paved:.2f} s after start ({paved - up:.2f} s after the service came up), "
              f"{res.paving_boxes} inner boxes")
        stored = cache_path(cfg, eps, "face", False, cache)  # the service writes it after it serves
        deadline = time.monotonic() + 60.0
        while not stored.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        paving = cached_pave(cfg, eps, directory=cache, progress=False)
        kinds = ("feasible", "inner") if args.points == "both" else (args.points,)
        sets = {kind: _queries(paving, args.queries, args.seed, kind) for kind in kinds}
        print("machine speed: the CPU time of a reference loop, lower is faster; the host moves it by up to 2x, "
              "and every figure below with it")
        p50s: dict[str, list[float]] = {}
        replays = itertools.count(1)

        def measured(condition: str) -> None:
            """A round of the planner, then the replay and paced floors of its very answers."""
            record: dict = {}
            answers = {kind: _round(executor, cli, args.robot, queries, args.smooth, record)
                       for kind, queries in sets.items()}
            with _replay_server(node, record, Path(cache), f"replay{next(replays)}", parent) as (floor_cli, paced_cli):
                for c in (floor_cli, paced_cli):  # a new server's first answer, not measured
                    _ask(executor, c, args.robot, *next(iter(sets.values()))[0], args.smooth)
                floor = {kind: (_floor(executor, floor_cli, args.robot, queries, args.smooth),
                                _floor(executor, paced_cli, args.robot, queries, args.smooth))
                         for kind, queries in sets.items()}
            for kind in sets:
                label = f"{kind} postures, {condition}"
                _print(label, answers[kind])
                _print_floor(*floor[kind], answers[kind])
                p50s.setdefault(label, []).append(_p50(answers[kind]))

        for r in range(max(args.rounds, 1)):
            print(f"round {r + 1}: machine speed: reference loop {reference_loop_ms():.0f} ms of CPU")
            measured("idle")
            if args.burn:
                with Burners(args.burn) as burn:
                    measured(f"--burn {args.burn}")
                print(f"  {burn.report().summary()}")
        if args.rounds > 1:
            print(f"round trip p50 over {args.rounds} rounds (ms):")
            for label, values in p50s.items():
                v = np.array(values) * 1e3
                print(f"  {label:<28} median {np.median(v):5.2f}, min {v.min():5.2f}, max {v.max():5.2f}: "
                      + " ".join(f"{x:.2f}" for x in v))
    finally:
        node.destroy_node()
        rclpy.shutdown()
        proc.terminate()
        proc.wait(timeout=10)
        shutil.rmtree(cache, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
