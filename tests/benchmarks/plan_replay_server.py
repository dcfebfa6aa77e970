#!/usr/bin/env python3
"""The transport floor of `plan_path`: a service that answers each request with a recorded response.

It serves ``replay/plan_path`` (b2p2_msgs/srv/PlanPath; the prefix is its second argument) on an
events executor, like the planner node, and answers a request with the response the planner gave
to the same start and goal (read once, at start-up, from a file of serialised responses), so its
round trip is what DDS, rclpy and the two (de)serialisations of that very trajectory cost,
without any planning.

``replay_paced/plan_path`` answers the same, after spinning the CPU for that response's own
``planning_time``: a service that works exactly as long as the planner did and plans nothing,
so its round trip is what a caller on this machine meets around that much work (the wake-ups
of processes that slept through it).

Usage: python plan_replay_server.py RESPONSES_FILE [PREFIX]   (a pickle: {(start, goal): serialised response};
       the services are PREFIX/plan_path and PREFIX_paced/plan_path, PREFIX "replay" by default)
"""

from __future__ import annotations

import pickle
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_harness import serve_until_stopped  # noqa: E402


def main() -> int:
    import rclpy
    from rclpy.serialization import deserialize_message

    from b2p2_msgs.srv import PlanPath

    recorded = pickle.loads(Path(sys.argv[1]).read_bytes())
    answers = {key: deserialize_message(raw, PlanPath.Response) for key, raw in recorded.items()}
    rclpy.init()
    node = rclpy.create_node("plan_replay_server")

    def reply(req, resp):
        found = answers.get((tuple(req.start), tuple(req.goal)))
        return found if found is not None else resp

    def paced(req, resp):
        t0 = time.perf_counter()
        answer = reply(req, resp)
        while time.perf_counter() < t0 + answer.planning_time:
            pass
        return answer

    prefix = sys.argv[2] if len(sys.argv) > 2 else "replay"
    node.create_service(PlanPath, f"{prefix}/plan_path", reply)
    node.create_service(PlanPath, f"{prefix}_paced/plan_path", paced)
    serve_until_stopped(node)
    return 0


if __name__ == "__main__":
    sys.exit(main())
