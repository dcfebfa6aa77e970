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
from typing import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args

    full = list(sys.argv if argv is None else ["sim", *argv])
    args = remove_ros_args(full)
    doc = (__doc__ or "").strip()
    ap = argparse.ArgumentParser(prog="sim", description=doc.splitlines()[0],
                                 epilog="Every option is also a ROS parameter (--ros-args -p name:=value); "
                                        "the options win. Parameters: world, physics_config, mass_model, "
                                        "real_time_factor, gui, direct_io, serial_devices, run_dir, ground_truth_rate, "
                                        "joint_states_rate, command_timeout, initial_theta, sensor_noise, seed, max_sim_time, "
                                        "diagnostics_period (s wall of /diagnostics).")
    ap.add_argument("--world", help="world name (b2p2_sim/config/worlds), YAML path or stair spec like 10x0.20x0.25")
    ap.add_argument("--gui", action="store_true", default=None, help="open the pybullet GUI")
    ap.add_argument("--real-time-factor", type=float, help="1.0 = real time, 0 = as fast as possible")
    ap.add_argument("--direct-io", action="store_true", default=None, help="actuators/command in, joint_states out")
    ap.add_argument("--run-dir", help="directory of the device symlinks")
    ap.add_argument("--mass-model", help="mass model of physics.yaml (calibrated, thesis)")
    ns = ap.parse_args(args[1:])
    overrides = {k: v for k, v in (("world", ns.world), ("gui", ns.gui), ("real_time_factor", ns.real_time_factor),
                                   ("direct_io", ns.direct_io), ("run_dir", ns.run_dir), ("mass_model", ns.mass_model))
                 if v is not None}

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    import threading

    # The options win over parameter files: they go last, as -p overrides.
    extra: list[str] = []
    for k, v in overrides.items():
        extra += ["-p", f"{k}:={str(v).lower() if isinstance(v, bool) else v}"]
    rclpy.init(args=full + (["--ros-args", *extra] if extra else []))
    node = None
    ex = None
    spin = None
    try:
        from b2p2_sim.sim_node import SimNode

        try:
            node = SimNode()
        except (ValueError, FileNotFoundError, KeyError) as exc:  # bad world / physics file / mass model
            print(f"sim: cannot start: {exc}", file=sys.stderr)
            return 2
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        spin = threading.Thread(target=ex.spin, name="executor", daemon=True)
        spin.start()
        node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if ex is not None:
            ex.shutdown(timeout_sec=2.0)
        if spin is not None:
            spin.join(timeout=2.0)
        if node is not None:
            node.close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
