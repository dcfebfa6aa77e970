"""planner: the plan_path service (b2p2_msgs/srv/PlanPath), guaranteed joint paths of n-stage VGSTVs.

A request names a configuration of the robots file (e.g. "b2p2", "thesis_2stage") or gives one
inline (stages, base_length, lower, upper, track_min, track_max), plus start and goal joint
vectors. The reply is a trajectory_msgs/JointTrajectory (joint_names of the configuration:
front_joint / elongation_joint for b2p2, q1..q2n otherwise; one point per waypoint, timed at
the joints' velocity limits) with the envelope of each waypoint, or an error code:
MALFORMED_REQUEST (also "too large: ..." beyond max_stages or the paving budget
max_paving_boxes / max_paving_seconds / max_paving_memory_mb), START_OUTSIDE, GOAL_OUTSIDE,
DIFFERENT_COMPONENTS, INTERNAL_ERROR, PAVING_IN_PROGRESS (a configuration not paved yet is paved
in a worker process; a request waits up to paving_wait for it, then gets this and retries;
requests of paved configurations are answered meanwhile). Along the
whole polyline (linear interpolation between waypoints) the hull perimeter is guaranteed inside
[L_min, L_max]. Angles of full-turn joints are unwrapped (continuous, may leave [-π, π]).
Pavings are computed on first use (or at start-up: precompute) and cached on disk (cache_dir). Publishes /diagnostics
(request and error counters) once per diagnostics_period. Documentation: b2p2_planning/doc/planner.md.
"""

from __future__ import annotations

import sys
import time

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from b2p2_control.node_runtime import node_main
from b2p2_control.parameters import ParameterTable, declare_table, load_table
from b2p2_core.planning.planner import PlanError, trajectory_times
from b2p2_core.rostime import split_seconds
from b2p2_msgs.srv import PlanPath
from b2p2_planning.service import PavingInProgress, PlannerPool, RequestError, TooLarge, joint_vector
from b2p2_planning.worker import WorkerClosed

EPILOG = ("Example: planner --ros-args -p precompute:=b2p2 -p cache_dir:=/tmp/b2p2_cache\n"
          "         planner --ros-args --params-file b2p2_planning/config/planner.yaml")


PARAMETERS: ParameterTable = load_table("b2p2_planning", "planner")


class PlannerNode(Node):
    """The plan_path service over a b2p2_planning.service.PlannerPool, with /diagnostics."""

    def __init__(self) -> None:
        super().__init__("planner")
        p = declare_table(self, PARAMETERS)
        method = str(p["paving_method"])
        if method not in ("sivia", "contractors"):
            self.get_logger().error(f"paving_method {method!r} is not 'sivia' or 'contractors': using 'sivia'")
            method = "sivia"
        self.pool = PlannerPool(p["robots_file"], p["cache_dir"], p["default_epsilon"], p["min_epsilon"],
                                p["max_planners"], p["cluster_size"], p["max_paving_boxes"], method,
                                max_stages=p["max_stages"], max_paving_seconds=p["max_paving_seconds"],
                                max_paving_memory=p["max_paving_memory_mb"] * 2.0**20, background=True,
                                on_ready=self._paving_ended)
        self.paving_wait = float(p["paving_wait"])
        # too_large: the MALFORMED_REQUEST replies that were over a limit (counted in both)
        self.counters = {"requests": 0, **{c.name.lower(): 0 for c in PlanError}, "too_large": 0}
        self.last_error = ""
        # precompute: paved in the background from the start; requests are answered meanwhile
        for name in filter(None, (s.strip() for s in str(p["precompute"]).split(","))):
            if name not in self.pool.named:
                self.get_logger().error(f"cannot precompute {name!r}: not a named configuration")
                continue
            self.pool.prepare(*self.pool.named[name])
        self.srv = self.create_service(PlanPath, "plan_path", self._on_request)
        self.diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_timer(float(p["diagnostics_period"]), self._publish_diagnostics)
        self.get_logger().info(f"plan_path ready; named configurations: {', '.join(sorted(self.pool.named))}")

    def _paving_ended(self, name: str, eps: float, planner, error) -> None:
        """The paving worker's report of a background paving (its thread: the logger is thread-safe)."""
        if isinstance(error, WorkerClosed):
            self.get_logger().info(f"paving {name!r} eps={eps:g} abandoned: the planner is stopping")
        elif planner is not None and error is not None:
            self.get_logger().warning(f"paving {name!r} eps={eps:g} served but not cached: {error}")
        elif planner is not None:
            st = planner.paving.stats
            self.get_logger().info(f"paving {name!r} eps={eps:g} ready: {planner.paving.size} inner boxes, "
                                   f"{planner.graph.n_components} components ({st.get('seconds', 0.0):.2f} s, "
                                   f"cached={st.get('cached')})")
        else:
            self.get_logger().error(f"paving {name!r} eps={eps:g} failed: {error}")

    def close(self) -> None:
        """Stop the paving worker at once (run_node calls it on the way out)."""
        self.pool.close()

    def _publish_diagnostics(self) -> None:
        st = DiagnosticStatus(name="planner: plan_path", hardware_id="b2p2_planning")
        errors = sum(v for k, v in self.counters.items() if k not in ("requests", "ok", "too_large"))
        st.level = DiagnosticStatus.OK if not self.last_error else DiagnosticStatus.WARN
        st.message = f"{self.counters['requests']} requests, {errors} errors" + (
            f"; last: {self.last_error}" if self.last_error else "")
        st.values = [KeyValue(key=k, value=str(v)) for k, v in
                     {**self.counters, "pavings_in_progress": self.pool.pending()}.items()]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diag.publish(msg)

    def _fail(self, resp, code: PlanError, message: str):
        resp.success = False
        resp.error_code = int(code)
        resp.message = message
        self.counters[code.name.lower()] += 1
        self.last_error = f"{code.name}: {message}"
        self.get_logger().warning(f"plan_path: {code.name}: {message}")
        return resp

    def _on_request(self, req, resp):
        t0 = time.perf_counter()
        self.counters["requests"] += 1
        try:
            cfg, eps = self.pool.resolve(req.robot, float(req.epsilon))
            if req.algorithm not in (PlanPath.Request.ALGORITHM_ASTAR, PlanPath.Request.ALGORITHM_DIJKSTRA):
                raise RequestError(f"unknown algorithm {req.algorithm}")
            start = joint_vector(req.start, cfg, "start")
            goal = joint_vector(req.goal, cfg, "goal")
            pl, _ = self.pool.planner(cfg, eps, wait=self.paving_wait)
            alg = "astar" if req.algorithm == PlanPath.Request.ALGORITHM_ASTAR else "dijkstra"
            res = pl.plan(start, goal, alg, smooth=bool(req.smooth))
        except PavingInProgress as exc:
            return self._fail(resp, PlanError.PAVING_IN_PROGRESS, str(exc))
        except TooLarge as exc:
            self.counters["too_large"] += 1
            return self._fail(resp, PlanError.MALFORMED_REQUEST, str(exc))
        except RequestError as exc:
            return self._fail(resp, PlanError.MALFORMED_REQUEST, str(exc))
        except MemoryError as exc:
            return self._fail(resp, PlanError.INTERNAL_ERROR, f"out of memory: {exc}")
        except Exception as exc:  # noqa: BLE001 - the service stays up
            return self._fail(resp, PlanError.INTERNAL_ERROR, f"{type(exc).__name__}: {exc}")
        resp.paving_boxes = int(pl.paving.size)
        resp.planning_time = time.perf_counter() - t0
        if not res.ok:
            return self._fail(resp, res.code, res.message)
        traj = JointTrajectory()
        # stamp zero: execute on receipt (JointTrajectory's convention); the caller, not the
        # planner, knows when the motion starts, and on which clock
        traj.joint_names = list(cfg.names)
        joints = cfg.to_joint(res.points)
        for q, t in zip(joints, trajectory_times(cfg, joints)):
            pt = JointTrajectoryPoint(positions=[float(v) for v in q])
            sec, nanosec = split_seconds(float(t))
            pt.time_from_start = Duration(sec=sec, nanosec=nanosec)
            traj.points.append(pt)
        resp.trajectory = traj
        resp.waypoint_envelopes = list(res.envelopes)
        resp.success = True
        resp.error_code = int(PlanError.OK)
        resp.message = res.message
        self.counters["ok"] += 1
        return resp


main = node_main("planner", __doc__, PlannerNode, parameters=PARAMETERS, epilog=EPILOG)


if __name__ == "__main__":
    sys.exit(main())
