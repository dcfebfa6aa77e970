"""The real planner node over DDS: plan_path success, every error code, the service stays up."""

from __future__ import annotations

import math
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from ros_harness import spinning_node, wait_for

pytest.importorskip("rclpy")


def executable(pkg: str, exe: str) -> str:
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    assert path.is_file(), f"{path} missing: run ./b2p2 setup"
    return str(path)


def test_help_exits_quickly() -> None:
    t0 = time.monotonic()
    out = subprocess.run([executable("b2p2_planning", "planner"), "--help"], capture_output=True, text=True,
                         timeout=30)
    assert out.returncode == 0 and "usage" in out.stdout and time.monotonic() - t0 < 10


def ask_until_paved(cli, spin, req, timeout: float = 60.0):
    """Call plan_path as a client should: a configuration being paved is asked again."""
    from b2p2_msgs.srv import PlanPath

    deadline = time.monotonic() + timeout
    while True:
        fut = cli.call_async(req)
        wait_for(fut.done, 60.0, spin, "plan_path response")
        res = fut.result()
        if res.error_code != PlanPath.Response.PAVING_IN_PROGRESS or time.monotonic() > deadline:
            return res
        assert "retry in" in res.message, res.message
        spin(0.2)


@pytest.fixture
def planner(processes, tmp_path):
    proc = processes.start([executable("b2p2_planning", "planner"), "--ros-args", "-p", "precompute:=b2p2",
                            "-p", f"cache_dir:={tmp_path}", "-p", "max_paving_boxes:=100000"], name="planner")
    from b2p2_msgs.srv import PlanPath

    with spinning_node("planning_test_client") as (node, spin):
        cli = node.create_client(PlanPath, "plan_path")
        wait_for(cli.service_is_ready, 60.0, spin, "plan_path service")

        def call(**kw):
            req = PlanPath.Request()
            for k, v in kw.items():
                if k == "robot":
                    for rk, rv in v.items():
                        setattr(req.robot, rk, rv)
                else:
                    setattr(req, k, v)
            return ask_until_paved(cli, spin, req)

        yield call, proc, node, spin


def test_plan_path_codes_and_recovery(planner) -> None:
    call, proc, node, spin = planner
    from b2p2_core.planning.checker import ExactChecker
    from b2p2_core.planning.configs import load_robot_configs
    from b2p2_core.robot import load_robot
    from b2p2_core.tension import tensioned_elongation
    from b2p2_msgs.srv import PlanPath

    r = load_robot()
    s = [-1.2, float(tensioned_elongation(r, -1.2))]
    g = [1.2, float(tensioned_elongation(r, 1.2))]
    ok = call(robot={"name": "b2p2"}, start=s, goal=g, smooth=True)
    assert ok.success and ok.error_code == PlanPath.Response.OK, ok.message
    assert list(ok.trajectory.joint_names) == ["front_joint", "elongation_joint"]
    pts = np.array([p.positions for p in ok.trajectory.points])
    assert np.allclose(pts[0], s) and np.allclose(pts[-1], g)
    assert len(ok.waypoint_envelopes) == len(pts) and ok.waypoint_envelopes[0] == "H132"
    times = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in ok.trajectory.points]
    assert all(b > a for a, b in zip(times, times[1:]))
    # a point due at 1.999999999999999 s once went out as (1 s, 0 ns), a second early
    edge = call(robot={"name": "b2p2"}, start=[-1.5, 0.17714797072011057],
                goal=[1.3778472106345143, 0.15046269347435803])
    assert edge.success, edge.message
    times = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in edge.trajectory.points]
    assert all(b > a for a, b in zip(times, times[1:])), times
    assert ok.paving_boxes > 100
    # the trajectory (as sent over DDS, in joint units) is verified by the exact checker
    cfg = load_robot_configs()["b2p2"][0]
    chk = ExactChecker(cfg)
    q = cfg.from_joint(pts)
    assert chk.check_path(q, [np.ones(len(chk.names), bool)] * (len(q) - 1), list(ok.waypoint_envelopes)).ok

    # Fig. 4.21 a: two components
    half = math.pi / 2
    inline = {"name": "", "stages": 1, "base_length": 9.75, "lower": [-half, 16.0], "upper": [half, 20.0],
              "track_min": 49.0, "track_max": 50.0}
    res = call(robot=inline, start=[0.9, 16.2], goal=[-0.9, 16.2], epsilon=1 / 128)
    assert res.error_code == PlanPath.Response.DIFFERENT_COMPONENTS, res.message
    res = call(robot=inline, start=[0.0, 17.0], goal=[0.9, 16.2], epsilon=1 / 128)
    assert res.error_code == PlanPath.Response.START_OUTSIDE
    res = call(robot=inline, start=[0.9, 16.2], goal=[0.0, 17.0], epsilon=1 / 128)
    assert res.error_code == PlanPath.Response.GOAL_OUTSIDE
    # Fig. 4.21 b: joined, Dijkstra
    joined = dict(inline, lower=[-half, 15.0])
    res = call(robot=joined, start=[0.9, 16.2], goal=[-0.9, 16.2], epsilon=1 / 128,
               algorithm=PlanPath.Request.ALGORITHM_DIJKSTRA)
    assert res.success, res.message
    assert res.waypoint_envelopes[0] == "H123" and res.waypoint_envelopes[-1] == "H132"

    malformed = [
        dict(robot={"name": "b2p2"}, start=[0.0], goal=g),  # wrong length
        dict(robot={"name": "b2p2"}, start=[float("nan"), 0.1], goal=g),  # NaN
        dict(robot={"name": "no_such_robot"}, start=s, goal=g),  # unknown name
        dict(robot=dict(inline, lower=[half, 16.0], upper=[-half, 20.0]), start=s, goal=g),  # inverted bounds
        dict(robot=dict(inline, lower=[-half]), start=s, goal=g),  # wrong bound length
        dict(robot=dict(inline, track_min=51.0, track_max=50.0), start=s, goal=g),  # inverted band
        dict(robot={"name": "b2p2"}, start=s, goal=g, epsilon=float("nan")),
        dict(robot={"name": "b2p2"}, start=s, goal=g, algorithm=7),
    ]

    def many(n: int) -> dict:  # an inline n-stage robot (the reviewer's hang: 6 stages, MemoryError: 8)
        return dict(robot={"name": "", "stages": n, "base_length": 12.5, "lower": [-math.pi, 5.0] * n,
                           "upper": [math.pi, 20.0] * n, "track_min": 30.0 * n, "track_max": 31.0 * n},
                    start=[0.0, 10.0] * n, goal=[0.5, 10.0] * n)

    too_large = [many(4), many(6), many(8), many(20)]  # beyond max_stages = 3 (default)
    for kw in malformed + too_large:
        t0 = time.monotonic()
        res = call(**kw)
        assert not res.success and res.error_code == PlanPath.Response.MALFORMED_REQUEST, (kw, res.message)
        assert res.message
        assert time.monotonic() - t0 < 10.0, "a rejected request must be answered at once"
    for kw in too_large:
        assert call(**kw).message.startswith("too large: robot.stages")
    # a request whose paving exceeds max_paving_boxes (100 000 here): MALFORMED_REQUEST "too large",
    # quickly, and the node lives
    two = {"name": "", "stages": 2, "base_length": 15.0, "lower": [-math.pi, 5.0, -math.pi, 5.0],
           "upper": [math.pi, 20.0, math.pi, 20.0], "track_min": 59.0, "track_max": 62.0}
    t0 = time.monotonic()
    res = call(robot=two, start=[0.0, 10.0, 0.0, 10.0], goal=[0.5, 10.0, 0.0, 10.0], epsilon=1 / 128)
    assert res.error_code == PlanPath.Response.MALFORMED_REQUEST and res.message.startswith("too large"), res.message
    assert "100000 boxes" in res.message and time.monotonic() - t0 < 10.0
    # still up and still right
    again = call(robot={"name": "b2p2"}, start=s, goal=g)
    assert again.success and proc.alive

    # diagnostics count the requests
    from diagnostic_msgs.msg import DiagnosticArray

    seen = []
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: seen.append(m), 10)
    wait_for(lambda: any(s.name == "planner: plan_path" for m in seen for s in m.status), 10.0, spin, "diagnostics")
    st = next(s for m in seen for s in m.status if s.name == "planner: plan_path")
    vals = {kv.key: kv.value for kv in st.values}
    n_large = 2 * len(too_large) + 1
    assert int(vals["malformed_request"]) == len(malformed) + n_large and int(vals["ok"]) >= 3
    assert int(vals["too_large"]) == n_large
    assert int(vals["internal_error"]) == 0 and int(vals["different_components"]) == 1


def test_paving_method_contractors_over_dds(processes, tmp_path) -> None:
    """paving_method:=contractors: Fig. 4.21 b planned through the flat posture (merged per-envelope
    contractor pavings) and verified by the exact checker; Fig. 4.21 a still two components."""
    processes.start([executable("b2p2_planning", "planner"), "--ros-args", "-p", f"cache_dir:={tmp_path}",
                     "-p", "paving_method:=contractors"], name="planner_contractors")
    from b2p2_core.planning.checker import ExactChecker
    from b2p2_core.planning.model import VgstvConfig
    from b2p2_msgs.srv import PlanPath

    half = math.pi / 2
    with spinning_node("planning_test_client_c") as (node, spin):
        cli = node.create_client(PlanPath, "plan_path")
        wait_for(cli.service_is_ready, 60.0, spin, "plan_path service")

        def call(q2_low: float):
            req = PlanPath.Request()
            req.robot.stages, req.robot.base_length = 1, 9.75
            req.robot.lower, req.robot.upper = [-half, q2_low], [half, 20.0]
            req.robot.track_min, req.robot.track_max = 49.0, 50.0
            req.start, req.goal, req.epsilon = [0.9, 16.2], [-0.9, 16.2], 1 / 256
            return ask_until_paved(cli, spin, req)

        ok = call(15.0)
        assert ok.success, ok.message
        pts = np.array([p.positions for p in ok.trajectory.points])
        assert {"H123", "H132"} <= set(ok.waypoint_envelopes)
        chk = ExactChecker(VgstvConfig(1, 9.75, (-half, 15.0), (half, 20.0), 49.0, 50.0))
        assert chk.check_path(pts, [np.ones(len(chk.names), bool)] * (len(pts) - 1),
                              list(ok.waypoint_envelopes)).ok
        assert call(16.0).error_code == PlanPath.Response.DIFFERENT_COMPONENTS


def test_a_long_paving_does_not_block_the_service_and_a_stop_ends_it(processes, tmp_path) -> None:
    """thesis_2stage (about 5 s of paving in the worker) asked with paving_wait 0.2 s: PAVING_IN_PROGRESS at
    once, b2p2 (precomputed) answered meanwhile, then the 2-stage answer, then its cache file; a second paving
    interrupted by SIGINT ends the node at once, cleanly."""
    from b2p2_core.planning.configs import load_robot_configs
    from b2p2_core.planning.paving import Paving, cache_path
    from b2p2_core.robot import load_robot
    from b2p2_core.tension import tensioned_elongation
    from b2p2_msgs.srv import PlanPath

    proc = processes.start([executable("b2p2_planning", "planner"), "--ros-args", "-p", "precompute:=b2p2",
                            "-p", f"cache_dir:={tmp_path}", "-p", "paving_wait:=0.2"], name="planner")
    r = load_robot()
    s = [-1.2, float(tensioned_elongation(r, -1.2))]
    g = [1.2, float(tensioned_elongation(r, 1.2))]
    with spinning_node("planning_paving_client") as (node, spin):
        cli = node.create_client(PlanPath, "plan_path")
        wait_for(cli.service_is_ready, 60.0, spin, "plan_path service")

        def ask(name: str, start, goal):
            req = PlanPath.Request()
            req.robot.name, req.start, req.goal = name, list(start), list(goal)
            t0 = time.monotonic()
            fut = cli.call_async(req)
            wait_for(fut.done, 60.0, spin, "plan_path response")
            return fut.result(), time.monotonic() - t0

        wait_for(lambda: ask("b2p2", s, g)[0].success, 30.0, spin, "b2p2 paved in the background")
        two = ([0.0, 10.0, 0.0, 10.0], [0.5, 10.0, 0.0, 10.0])
        first, took = ask("thesis_2stage", *two)
        assert first.error_code == PlanPath.Response.PAVING_IN_PROGRESS and "retry in" in first.message, first.message
        assert took < 2.0, took
        during = [ask("b2p2", s, g) for _ in range(3)]
        assert all(res.success and t < 1.0 for res, t in during), [(res.message, t) for res, t in during]
        answers = []
        wait_for(lambda: answers.append(ask("thesis_2stage", *two)[0]) or
                 answers[-1].error_code != PlanPath.Response.PAVING_IN_PROGRESS, 60.0, spin, "the 2-stage paving")
        assert answers[-1].error_code != PlanPath.Response.INTERNAL_ERROR, answers[-1].message
        assert answers[-1].paving_boxes > 10000
        # served first, then stored: the cache file appears and reads back as the same paving
        cfg, eps = load_robot_configs()["thesis_2stage"]
        stored = cache_path(cfg, eps, "face", False, tmp_path)
        wait_for(stored.is_file, 30.0, spin, "the 2-stage paving's cache file")
        assert Paving.load(stored, cfg, eps).size == answers[-1].paving_boxes
        # a new paving (a finer precision), interrupted
        req = PlanPath.Request()
        req.robot.name, req.start, req.goal, req.epsilon = "thesis_2stage", two[0], two[1], 1 / 128
        res = cli.call_async(req)
        wait_for(res.done, 10.0, spin, "the finer request's first answer")
        assert res.result().error_code == PlanPath.Response.PAVING_IN_PROGRESS
    t0 = time.monotonic()
    code = proc.stop(timeout=10)
    assert code == 0 and time.monotonic() - t0 < 5.0, (code, time.monotonic() - t0)
    assert "Traceback" not in proc.output()
    # the abandoned paving is reported as such, not as a failure
    assert "abandoned: the planner is stopping" in proc.output() and "[ERROR]" not in proc.output(), proc.output()
