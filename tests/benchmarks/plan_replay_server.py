#!/usr/bin/env python3
"""The transport floor of `plan_path`: a service that answers each request with a recorded response.

It serves ``replay/plan_path`` (b2p2_msgs/srv/PlanPath) on an events executor, like the planner
node, and answers a request with the response the planner gave to the same start and goal (read
once, at start-up, from a file of serialised responses), so its round trip is what DDS, rclpy and
the two (de)serialisations of that very trajectory cost, without any planning.

Usage: python plan_replay_server.py RESPONSES_FILE   (a pickle: {(start, goal): serialised response})
"""

from __future__ import annotations

import pickle
import sys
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

    node.create_service(PlanPath, "replay/plan_path", reply)
    serve_until_stopped(node)
    return 0


if __name__ == "__main__":
    sys.exit(main())
