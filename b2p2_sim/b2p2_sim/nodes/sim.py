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

    import signal
    import threading

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    # The options win over parameter files: they go last, as -p overrides.
    extra: list[str] = []
    for k, v in overrides.items():
        extra += ["-p", f"{k}:={str(v).lower() if isinstance(v, bool) else v}"]
    # Our own SIGINT / SIGTERM handling: the signal only asks the physics loop to stop; the
    # executor, the node, pybullet and the context are then closed in order by this thread
    # (rclpy's handler would shut the context down under a running publish or spin).
    from b2p2_core.signal_flag import SignalFlag

    stop = SignalFlag()  # set by the handler: no lock (threading.Event.set could deadlock it)
    node = None

    def on_signal(_signum: int, _frame: object) -> None:
        stop.set()
        if node is not None:
            node.stop()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=full + (["--ros-args", *extra] if extra else []), signal_handler_options=SignalHandlerOptions.NO)
    ex = None
    spin = None
    try:
        from b2p2_sim.sim_node import SimNode

        try:
            node = SimNode()
        except (ValueError, FileNotFoundError, KeyError) as exc:  # bad world / physics file / mass model
            print(f"sim: cannot start: {exc}", file=sys.stderr)
            return 2
        if stop.is_set():
            return 0
        ex = EventsExecutor()
        ex.add_node(node)
        spin = threading.Thread(target=_spin, args=(ex, stop), name="executor", daemon=True)
        spin.start()
        node.run()
        if stop.is_set():
            node.get_logger().info("stop requested: shutting down")
    except ExternalShutdownException:
        pass
    finally:
        stop.set()
        if ex is not None:
            ex.wake()
        if spin is not None:
            spin.join(timeout=5.0)
        if ex is not None:
            ex.shutdown(timeout_sec=2.0)
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


def _spin(ex, stop) -> None:
    """The executor's thread: callbacks until ``stop`` (checked every 0.1 s)."""
    from rclpy.executors import ExternalShutdownException

    try:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass


if __name__ == "__main__":
    sys.exit(main())
