"""B2P2 bringup for a real ROS 2 Jazzy install: the same graph as `ros2 run b2p2_control bringup`.

    ros2 launch b2p2_control b2p2.launch.py mode:=sim            # simulated robot (default)
    ros2 launch b2p2_control b2p2.launch.py mode:=teleop joystick:=true
    ros2 launch b2p2_control b2p2.launch.py mode:=hardware hosts:=robot
    ros2 launch b2p2_control b2p2.launch.py mode:=teleop hosts:=operator   # operator station

It reads share/b2p2_control/config/system.yaml, the file the bringup executable reads, so
both start the same processes with the same parameter files.
"""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from b2p2_core.bringup.system import load_system, resolve_package_file, substitute


def _share(pkg: str) -> Path:
    return Path(get_package_share_directory(pkg))


def _nodes(context, *_args, **_kwargs):
    mode = LaunchConfiguration("mode").perform(context)
    hosts = [h for h in LaunchConfiguration("hosts").perform(context).split(",") if h]
    joystick = LaunchConfiguration("joystick").perform(context).lower() in ("1", "true", "yes")
    system_file = LaunchConfiguration("system").perform(context) or str(_share("b2p2_control") / "config" / "system.yaml")
    system = load_system(system_file)
    run_dir = LaunchConfiguration("run_dir").perform(context) or str(
        Path("bags") / datetime.now(timezone.utc).strftime("run_%Y%m%dT%H%M%SZ"))
    variables = {**system.variables, "run_dir": run_dir, "bag_dir": f"{run_dir}/bag",
                 "log_dir": f"{run_dir}/logs", "mode": mode}
    actions = []
    for spec in system.select(mode, hosts, {"joystick": joystick}):
        params = [str(resolve_package_file(substitute(ref, variables), _share)) for ref in spec.params_files]
        inline = {k: substitute(v, variables) for k, v in
                  {**system.mode_parameters.get(mode, {}), **spec.parameters}.items()}
        actions.append(Node(
            package=spec.package, executable=spec.executable, name=spec.node_name,
            parameters=[*params, inline] if inline else params,
            arguments=[str(substitute(a, variables)) for a in spec.args],
            remappings=list(spec.remappings.items()), output="screen",
            # A required process ends the launch, as it ends the bringup.
            on_exit=None,
        ))
    return actions


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("mode", default_value="sim", description="sim, teleop or hardware"),
        DeclareLaunchArgument("hosts", default_value="robot,operator", description="robot, operator or both"),
        DeclareLaunchArgument("joystick", default_value="false", description="start the joystick driver"),
        DeclareLaunchArgument("system", default_value="", description="system file (default: the installed one)"),
        DeclareLaunchArgument("run_dir", default_value="", description="bags and logs directory"),
        OpaqueFunction(function=_nodes),
    ])
