"""B2P2 bringup for a real ROS 2 Jazzy install: the same graph as `ros2 run b2p2_control bringup`.

    ros2 launch b2p2_control b2p2.launch.py mode:=sim            # simulated robot (default)
    ros2 launch b2p2_control b2p2.launch.py mode:=teleop joystick:=true
    ros2 launch b2p2_control b2p2.launch.py mode:=hardware hosts:=robot
    ros2 launch b2p2_control b2p2.launch.py mode:=teleop hosts:=operator   # operator station

It reads share/b2p2_control/config/system.yaml, the file the bringup executable reads, so
both start the same processes with the same parameter files, and it ends the same way:

* a ``required`` process that exits ends the launch (``on_exit=Shutdown()``);
* when the ``until`` process exits (sim mode: climb_mission, when the robot reached the top
  or failed), the processes that write the run's bag (those given ``${bag_dir}``: the
  recorder) are stopped with SIGINT so the bag closes, then the system file's ``finally``
  steps run one after the other (``bag analyze`` of the run's bag: report.json, plots and
  the summary on the screen), then the launch shuts down. Without ``finally`` steps for
  the mode, the ``until`` process's exit shuts the launch down at once.
* Ctrl-C shuts everything down at once (launch starts no process once shutting down): the
  final steps do not run; their command lines are printed so they can be run by hand.

DDS, the bringup's rule (b2p2_core.bringup.dds): every node gets ROS_DOMAIN_ID and
ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST for sim/teleop with both hosts; SUBNET for
hardware mode or one host alone, said in one line), ROS_LOCALHOST_ONLY is unset.
Arguments ``domain_id`` (default: ROS_DOMAIN_ID of the environment, else derived from the
login name) and ``discovery_range``.

Unlike the bringup executable, `ros2 launch` does not exit with the mission's code; the
``until`` process's exit code is logged (with the signal's name if it died from one).
"""

from __future__ import annotations

import os
from datetime import UTC, datetime
from pathlib import Path

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    EmitEvent,
    ExecuteProcess,
    LogInfo,
    OpaqueFunction,
    RegisterEventHandler,
    Shutdown,
    UnsetEnvironmentVariable,
)
from launch.event_handlers import OnShutdown
from launch.events import matches_action
from launch.events.process import ShutdownProcess
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from b2p2_core.bringup.dds import DdsScope, dds_scope, login_name
from b2p2_core.bringup.supervisor import ProcessEnd
from b2p2_core.bringup.system import (
    HOSTS,
    ProcessSpec,
    SystemSpec,
    load_system,
    parse_hosts,
    resolve_package_file,
    substitute,
    taskset_prefix,
)


def _share(pkg: str) -> Path:
    return Path(get_package_share_directory(pkg))


def _executable(pkg: str, exe: str) -> str:
    """Where `ros2 run pkg exe` finds the executable."""
    return str(Path(get_package_prefix(pkg)) / "lib" / pkg / exe)


def _writes_bag(spec: ProcessSpec) -> bool:
    """Does this process write the run's bag (the finally steps read it)?"""
    values = [*spec.args, *(str(v) for v in spec.parameters.values())]
    return any("${bag_dir}" in v or "${run_dir}/bag" in v for v in values)


class _EndOfRun:
    """The launch-side twin of the bringup's ending: stop the bag writers, wait for them,
    run the finally steps in order, then shut down."""

    def __init__(self, writers: set[str], finals: list[tuple[str, list[str]]]) -> None:
        self.writers: dict[str, Node] = {}      # process name -> its Node action (filled by _nodes)
        self.alive = set(writers)               # writers not exited yet
        self.finals = finals                    # (name, cmd) of each finally step
        self.ending = False
        self.finals_started = False

    def _run_finals(self) -> list:
        self.finals_started = True
        if not self.finals:
            return [Shutdown(reason="run finished")]
        step: list = [Shutdown(reason="run finished; final steps done")]
        for name, cmd in reversed(self.finals):  # each step's exit starts the next one
            step = [LogInfo(msg=f"{name}: {' '.join(cmd)}"),
                    ExecuteProcess(cmd=cmd, name=name, output="screen", on_exit=step)]
        return step

    def until_exited(self, name: str):
        """on_exit of the ``until`` process: (ProcessExited event, LaunchContext) -> actions."""
        def handler(event, context):
            if self.ending or getattr(context, "is_shutdown", False):  # Ctrl-C: on_shutdown speaks
                return None
            self.ending = True
            rc = getattr(event, "returncode", None)
            said = LogInfo(msg=f"{name} finished ({'?' if rc is None else ProcessEnd(name, rc).label()}); "
                               "ending the run")
            if not self.finals:
                return [said, Shutdown(reason=f"{name} finished")]
            if not self.alive:
                return [said, *self._run_finals()]
            return [said, LogInfo(msg=f"stopping {', '.join(sorted(self.alive))} so the bag closes"),
                    *(EmitEvent(event=ShutdownProcess(process_matcher=matches_action(self.writers[w])))
                      for w in sorted(self.alive))]
        return handler

    def writer_exited(self, name: str, required: bool):
        """on_exit of a bag writer: the finally steps start once every writer has exited."""
        def handler(_event, context):
            self.alive.discard(name)
            if getattr(context, "is_shutdown", False):
                return None
            if self.ending:
                return None if self.alive or self.finals_started else self._run_finals()
            if required:
                return [Shutdown(reason=f"required process {name} exited")]
            return None
        return handler

    def on_shutdown(self, _event, _context):
        """At a shutdown before the final steps ran (Ctrl-C, a required process died)."""
        if self.finals_started or not self.finals:
            return None
        return [LogInfo(msg="final steps not run (launch shutting down); run them with: "
                            + "; ".join(" ".join(cmd) for _n, cmd in self.finals))]


def _dds(context, system: SystemSpec, mode: str, hosts: list[str]) -> DdsScope:
    """The run's DDS settings, from the launch arguments and the launch's environment."""
    domain = LaunchConfiguration("domain_id").perform(context).strip()
    discovery = LaunchConfiguration("discovery_range").perform(context).strip()
    environ = getattr(context, "environment", os.environ)
    return dds_scope(mode, hosts, HOSTS, environ, login_name(), system.subnet_modes,
                     domain_id=domain or None, discovery_range=discovery or None)


def _dds_actions(scope: DdsScope) -> list:
    """Unset ROS_LOCALHOST_ONLY (it would override the range) and say what the run uses."""
    said = [scope.summary(), scope.network_line(), *scope.notes]
    return [UnsetEnvironmentVariable(name="ROS_LOCALHOST_ONLY"), *(LogInfo(msg=m) for m in said if m)]


def _nodes(context, *_args, **_kwargs):
    mode = LaunchConfiguration("mode").perform(context)
    hosts = parse_hosts(LaunchConfiguration("hosts").perform(context))
    joystick = LaunchConfiguration("joystick").perform(context).lower() in ("1", "true", "yes")
    system_file = LaunchConfiguration("system").perform(context) or str(_share("b2p2_control") / "config" / "system.yaml")
    system = load_system(system_file)
    run_dir = str(Path(LaunchConfiguration("run_dir").perform(context) or
                       Path("bags") / datetime.now(UTC).strftime("run_%Y%m%dT%H%M%SZ")).absolute())
    variables = {**system.variables, "run_dir": run_dir, "bag_dir": f"{run_dir}/bag",
                 "log_dir": f"{run_dir}/logs", "mode": mode}
    selected = system.select(mode, hosts, {"joystick": joystick})
    finals = [(step.name, [_executable(step.package, step.executable),
                           *(str(substitute(a, variables)) for a in step.args)])
              for step in system.finally_steps if mode in step.modes]
    if not any(_writes_bag(s) for s in selected):
        finals = []  # no bag on this host: nothing to analyse
    end = _EndOfRun({s.name for s in selected if _writes_bag(s)}, finals)
    scope = _dds(context, system, mode, hosts)
    actions: list = _dds_actions(scope)
    available = os.sched_getaffinity(0)
    for spec in selected:
        cpus = system.cpus(spec, mode, available)
        params = [str(resolve_package_file(substitute(ref, variables), _share)) for ref in spec.params_files]
        inline = {k: substitute(v, variables) for k, v in
                  {**system.mode_parameters.get(mode, {}), **spec.parameters}.items()}
        if spec.until:  # the system ends when it exits (the bringup's rule)
            on_exit = end.until_exited(spec.name)
        elif spec.name in end.alive:
            on_exit = end.writer_exited(spec.name, spec.required)
        elif spec.required:  # a required process ends the launch, as it ends the bringup
            on_exit = [Shutdown(reason=f"required process {spec.name} exited")]
        else:
            on_exit = None
        node = Node(
            package=spec.package, executable=spec.executable, name=spec.node_name,
            parameters=[*params, inline] if inline else params,
            arguments=[str(substitute(a, variables)) for a in spec.args],
            remappings=list(spec.remappings.items()), output="screen",
            additional_env={"B2P2_RUN_DIR": run_dir, **scope.variables()},
            on_exit=on_exit,
            # the system file's CPU set, as the bringup's sched_setaffinity (util-linux taskset)
            **({"prefix": taskset_prefix(cpus)} if cpus else {}),
        )
        if spec.name in end.alive:
            end.writers[spec.name] = node
        actions.append(node)
    actions.append(RegisterEventHandler(OnShutdown(on_shutdown=end.on_shutdown)))
    return actions


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("mode", default_value="sim", description="sim, teleop or hardware"),
        DeclareLaunchArgument("hosts", default_value="robot,operator",
                              description="robot, operator or both (robot,operator)"),
        DeclareLaunchArgument("joystick", default_value="false", description="start the joystick driver"),
        DeclareLaunchArgument("system", default_value="", description="system file (default: the installed one)"),
        DeclareLaunchArgument("run_dir", default_value="", description="bags and logs directory"),
        DeclareLaunchArgument("domain_id", default_value="",
                              description="ROS_DOMAIN_ID of every node (default: the environment's, "
                                          "else derived from the login name, 1-101)"),
        DeclareLaunchArgument("discovery_range", default_value="",
                              description="LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT (default: LOCALHOST for "
                                          "sim/teleop on one host, SUBNET for hardware or one host alone)"),
        OpaqueFunction(function=_nodes),
    ])
