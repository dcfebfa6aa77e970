"""`ros2 run b2p2_sim sim`: B2P2 simulated in pybullet (b2p2_core.sim), headless by default.

Publishes /clock (simulation time), sim/ground_truth (b2p2_msgs/GroundTruth) and
sim/tension_events (b2p2_msgs/TensionEvent); serves sim/rerail and sim/reset (std_srvs/Trigger). The
robot's electronics are pseudo-terminals speaking the sensor-board and motor-board
protocols (symlinks in run_dir: sensor_board, motor_<joint>), for the unchanged driver
nodes; with direct_io:=true it consumes actuators/command and publishes joint_states
itself. See b2p2_sim/doc/simulator.md.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from b2p2_control.node_runtime import node_arguments, run_node
from b2p2_sim.sim_node import PARAMETERS, SimNode

EPILOG = "Every option is also a ROS parameter (--ros-args -p name:=value, see --list-parameters); the options win."


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="sim", description=(__doc__ or "").strip().splitlines()[0], epilog=EPILOG)
    ap.add_argument("--world", help="world name (b2p2_sim/config/worlds), YAML path or stair spec like 10x0.20x0.25")
    ap.add_argument("--gui", action="store_true", default=None, help="open the pybullet GUI")
    ap.add_argument("--real-time-factor", type=float, help="1.0 = real time, 0 = as fast as possible")
    ap.add_argument("--direct-io", action="store_true", default=None, help="actuators/command in, joint_states out")
    ap.add_argument("--run-dir", help="directory of the device symlinks")
    ap.add_argument("--mass-model", help="mass model of physics.yaml (calibrated, thesis)")
    ns, full = node_arguments("sim", __doc__ or "", argv, ap, parameters=PARAMETERS)
    overrides = {k: v for k, v in (("world", ns.world), ("gui", ns.gui), ("real_time_factor", ns.real_time_factor),
                                   ("direct_io", ns.direct_io), ("run_dir", ns.run_dir), ("mass_model", ns.mass_model))
                 if v is not None}
    # The options win over parameter files: they go last, as -p overrides.
    extra: list[str] = []
    for k, v in overrides.items():
        extra += ["-p", f"{k}:={str(v).lower() if isinstance(v, bool) else v}"]
    # The physics loop owns the main thread (SimNode.run, until SimNode.stop, which a signal
    # calls); the executor spins beside it. A bad world, physics file or mass model is one line.
    return run_node(SimNode, full + (["--ros-args", *extra] if extra else []), main_loop=True,
                    start_errors=(ValueError, FileNotFoundError, KeyError))


if __name__ == "__main__":
    sys.exit(main())
