"""Which ROS nodes run in a DDS domain, asked of DDS itself (for the bringup's domain claim).

The question is asked in a process of its own (``python -m b2p2_control.dds_probe DOMAIN RANGE
WAIT [NAME...]``, one JSON list of node names on stdout): the bringup, which supervises the
whole run, never holds a DDS participant, whose teardown can deadlock (:mod:`b2p2_control.dds_teardown`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence

PROBE_NODE = "_b2p2_domain_probe"  # a leading underscore: hidden from node lists

#: s the probe listens for a domain's nodes. Fast DDS announces a participant at its start and
#: then every 3 s: a probe that misses the answer to its own first announcements sees a running
#: node only at that node's next announcement. Measured here (a node already running, load 14 on
#: 2 cores): 16 probes saw it after 0.4-0.7 s (3 of them) or 2.1-3.3 s (13); a 1 s window missed it
#: in most of them. A free domain costs the whole window at the bringup's start.
PROBE_WINDOW = 4.0
PROBE_START_S = 60.0  # s: the probe process's start-up (rclpy's import, loaded machine) and its end


class ProbeFailed(RuntimeError):
    """The probe process did not answer (its status and the end of its stderr in the message)."""


def nodes_in_domain(domain_id: int, discovery_range: str, wait_s: float = PROBE_WINDOW,
                    looking_for: frozenset[str] = frozenset()) -> set[str]:
    """Names of the nodes discovered in ``domain_id`` within ``wait_s`` s (sooner once one of
    ``looking_for`` is seen), discovering with ``discovery_range`` as the run itself will."""
    cmd = [sys.executable, "-m", "b2p2_control.dds_probe", str(domain_id), discovery_range, f"{wait_s:g}",
           *sorted(looking_for)]
    try:
        # a session of its own: a Ctrl-C at the terminal is the bringup's to handle, not the probe's
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=wait_s + PROBE_START_S,
                              start_new_session=True)
    except subprocess.TimeoutExpired as exc:
        raise ProbeFailed(f"the DDS probe of domain {domain_id} did not end within {exc.timeout:g} s") from None
    for line in reversed(done.stdout.splitlines() if done.returncode == 0 else []):
        try:
            names = json.loads(line)
        except ValueError:
            continue  # a log line (RCUTILS_LOGGING_USE_STDOUT)
        if isinstance(names, list):
            return set(names)
    raise ProbeFailed(f"the DDS probe of domain {domain_id} failed (exit status {done.returncode}): "
                      f"{done.stderr.strip()[-500:]}")


def probe_here(domain_id: int, wait_s: float, looking_for: frozenset[str]) -> set[str]:
    """:func:`nodes_in_domain`, in this process (its discovery range from the environment)."""
    import rclpy

    from b2p2_control.dds_teardown import ParticipantKeeper

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    probe = ParticipantKeeper(ctx, PROBE_NODE)
    seen: set[str] = set()
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline and not seen & looking_for:
        seen |= {name for name, _ns in probe.node.get_node_names_and_namespaces()}
        time.sleep(0.05)  # discovery runs in DDS's own threads; this only polls its graph
    seen.discard(PROBE_NODE)
    print(json.dumps(sorted(seen)), flush=True)
    if probe.release():
        rclpy.try_shutdown(context=ctx)
    return seen


def main(argv: Sequence[str] | None = None) -> int:
    from b2p2_control.dds_teardown import exit_status

    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) < 3:
        print("usage: python -m b2p2_control.dds_probe DOMAIN_ID DISCOVERY_RANGE WAIT_S [NODE_NAME...]",
              file=sys.stderr)
        return 2
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = args[1]  # Jazzy's: the deprecated one must not override it
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    probe_here(int(args[0]), float(args[2]), frozenset(args[3:]))
    return exit_status(0)


if __name__ == "__main__":
    sys.exit(main())
