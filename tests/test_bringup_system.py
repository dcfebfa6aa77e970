"""The system file and the launch files name only executables and files that exist.

The launch files' tests (``test_launch_file_structure_*``) check each file's structure against
the Jazzy launch API: ros2/launch and launch_ros are not installable here, so the file runs
against test doubles of exactly the API's names that record the actions, substitutions and
event handlers it builds. They do not run launch itself.
"""

from __future__ import annotations

import ast
import os
import sys
import types
from pathlib import Path

import pytest
import yaml

pytest.importorskip("ament_index_python")
from ament_index_python.packages import get_package_prefix, get_package_share_directory  # noqa: E402

from b2p2_core.bringup.system import load_system, parse_hosts, ros_arguments, system_from_mapping  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SYSTEM = ROOT / "b2p2_control" / "config" / "system.yaml"
LAUNCH_DIR = ROOT / "b2p2_control" / "launch"


def _share(pkg: str) -> Path:
    return Path(get_package_share_directory(pkg))


def _variables(system) -> dict[str, str]:
    return {**system.variables, "run_dir": "/tmp/r", "bag_dir": "/tmp/r/bag", "log_dir": "/tmp/r/logs", "mode": "x"}


def test_installed_system_file_is_the_source_one():
    assert (_share("b2p2_control") / "config" / "system.yaml").read_text() == SYSTEM.read_text()


@pytest.mark.parametrize("mode", ["sim", "teleop", "hardware"])
def test_every_process_of_every_mode_exists(mode):
    system = load_system(SYSTEM)
    procs = system.select(mode, conditions={"joystick": True})
    assert procs, f"mode {mode} starts nothing"
    names = {p.executable for p in procs}
    assert {"tension_servo", "motor_driver", "sensor_board_driver", "recorder"} <= names
    assert ("sim" in names) == (mode != "hardware")
    for spec in procs:
        exe = Path(get_package_prefix(spec.package)) / "lib" / spec.package / spec.executable
        assert exe.is_file(), f"{spec.name}: {exe} missing"
        argv = ros_arguments(spec, system.mode_parameters[mode], _share, variables=_variables(system))
        for i, a in enumerate(argv):
            if a == "--params-file":
                assert Path(argv[i + 1]).is_file(), f"{spec.name}: parameter file {argv[i + 1]} missing"
    for step in system.finally_steps:
        assert (Path(get_package_prefix(step.package)) / "lib" / step.package / step.executable).is_file()


def test_system_file_errors_are_clear():
    with pytest.raises(ValueError, match="unknown modes"):
        system_from_mapping({"modes": ["sim"], "processes": [{"name": "a", "package": "p", "modes": ["x"]}]})
    with pytest.raises(ValueError, match="duplicate"):
        system_from_mapping({"modes": ["sim"], "processes": [{"name": "a", "package": "p"}, {"name": "a", "package": "p"}]})
    with pytest.raises(ValueError, match="missing or bad field"):
        system_from_mapping({"modes": ["sim"], "processes": [{"name": "a"}]})


def test_cpu_sets_resolve_against_the_available_cpus_and_bad_ones_are_refused():
    system = system_from_mapping({"modes": ["sim", "hardware"], "cpu_sets": {"control": {"hardware": [-1]},
                                                                             "pair": {"sim": [0, 1]}},
                                  "processes": [{"name": "a", "package": "p", "cpu_set": "control"},
                                                {"name": "b", "package": "p"}]})
    a, b = system.processes
    assert system.cpus(a, "hardware", {0, 1, 2, 3}) == (3,)
    assert system.cpus(a, "hardware", {5, 2}) == (5,)          # indexes into the CPUs available
    assert system.cpus(a, "sim", {0, 1}) == system.cpus(b, "hardware", {0, 1}) == ()  # any CPU
    pair = system_from_mapping({"modes": ["sim"], "cpu_sets": {"pair": {"sim": [0, 1]}},
                                "processes": [{"name": "c", "package": "p", "cpu_set": "pair"}]})
    with pytest.raises(ValueError, match="CPU index 1, but 1 CPU.s. are available"):
        pair.cpus(pair.processes[0], "sim", {0})
    with pytest.raises(ValueError, match="cpu_set 'none' is not in cpu_sets"):
        system_from_mapping({"modes": ["sim"], "processes": [{"name": "a", "package": "p", "cpu_set": "none"}]})
    with pytest.raises(ValueError, match="unknown modes"):
        system_from_mapping({"modes": ["sim"], "cpu_sets": {"c": {"hw": [0]}}, "processes": []})
    with pytest.raises(ValueError, match="must be CPU indexes"):
        system_from_mapping({"modes": ["sim"], "cpu_sets": {"c": {"sim": ["last"]}}, "processes": []})


def test_shipped_hardware_mode_runs_the_robot_side_on_one_cpu():
    system = load_system(SYSTEM)
    pinned = {p.name for p in system.select("hardware") if system.cpus(p, "hardware", {0, 1})}
    assert pinned == {"motor_driver_hw", "sensor_board_driver_hw", "tension_servo", "stair_climber", "recorder"}
    assert {system.cpus(p, "hardware", {0, 1}) for p in system.select("hardware") if p.name in pinned} == {(1,)}
    assert not any(system.cpus(p, "sim", {0, 1}) for p in system.select("sim"))


def test_hosts_parse_and_bad_hosts_are_refused():
    assert parse_hosts("both") == parse_hosts("robot,operator") == ["robot", "operator"]
    assert parse_hosts(" operator ") == ["operator"]
    with pytest.raises(ValueError, match="unknown host 'robt'"):
        parse_hosts("robt")
    with pytest.raises(ValueError, match="no host"):
        parse_hosts(",")


def test_bringup_hosts_both_is_the_whole_graph():
    import subprocess

    exe = Path(get_package_prefix("b2p2_control")) / "lib" / "b2p2_control" / "bringup"

    def dry(hosts: str) -> subprocess.CompletedProcess:
        return subprocess.run([str(exe), "--dry-run", "--joystick", "yes", "--run-dir", "/tmp/b2p2_dry",
                               "--hosts", hosts], capture_output=True, text=True, timeout=60)
    both, default = dry("both"), dry("robot,operator")
    assert both.returncode == 0 and both.stdout == default.stdout, both.stderr
    names = {line.split(":")[0] for line in both.stdout.splitlines()}
    assert names == {p.name for p in load_system(SYSTEM).select("sim", conditions={"joystick": True})}
    bad = dry("robt")
    assert bad.returncode == 2 and "unknown host 'robt'" in bad.stderr


# The launch API the launch files may use: names taken from ros2/launch and ros2/launch_ros
# (branch jazzy): launch/__init__.py, launch/actions/__init__.py, launch/event_handlers/__init__.py,
# launch/events/__init__.py, launch/events/process/__init__.py, launch/substitutions/__init__.py,
# launch_ros/actions/__init__.py. The test doubles below exist only for these names, so a launch
# file importing anything else fails here as it would on a real install.
JAZZY_LAUNCH_API = {
    "launch": {"LaunchDescription", "LaunchContext", "LaunchService", "Action", "Event", "EventHandler",
               "Substitution", "Condition"},
    "launch.actions": {"DeclareLaunchArgument", "EmitEvent", "ExecuteLocal", "ExecuteProcess", "GroupAction",
                       "IncludeLaunchDescription", "LogInfo", "OpaqueFunction", "OpaqueCoroutine",
                       "RegisterEventHandler", "SetEnvironmentVariable", "SetLaunchConfiguration", "Shutdown",
                       "TimerAction", "UnregisterEventHandler", "UnsetEnvironmentVariable"},
    "launch.event_handlers": {"OnExecutionComplete", "OnProcessExit", "OnProcessIO", "OnProcessStart",
                              "OnShutdown", "event_named"},
    "launch.events": {"matches_action", "Shutdown", "TimerEvent", "ExecutionComplete"},
    "launch.events.process": {"ProcessExited", "ProcessStarted", "ShutdownProcess", "SignalProcess",
                              "matches_name", "matches_pid", "matches_executable"},
    "launch.substitutions": {"LaunchConfiguration", "EnvironmentVariable", "PathJoinSubstitution",
                             "PythonExpression", "TextSubstitution", "FindExecutable"},
    "launch_ros.actions": {"Node", "ComposableNodeContainer", "LoadComposableNodes", "PushRosNamespace",
                           "SetParameter", "SetRemap"},
}


class _Recorded:
    """Test double for launch / launch_ros classes (not installable here): records the
    arguments the launch file gives them."""

    made: list[_Recorded] = []

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs
        _Recorded.made.append(self)


class _Matcher:
    """Double of launch.events.matches_action(action): remembers its target."""

    def __init__(self, target):
        self.target = target

    def __call__(self, action):
        return action is self.target


class _Exited:
    """Double of launch.events.process.ProcessExited."""

    def __init__(self, returncode: int):
        self.returncode = returncode


def _install_launch_doubles(monkeypatch, values: dict[str, str]) -> None:
    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, _context):
            return values.get(self.name, "")

    special = {("launch.substitutions", "LaunchConfiguration"): LaunchConfiguration,
               ("launch.events", "matches_action"): _Matcher}
    for mod_name in ["launch_ros", *JAZZY_LAUNCH_API]:
        mod = types.ModuleType(mod_name)
        for name in JAZZY_LAUNCH_API.get(mod_name, ()):
            setattr(mod, name, special.get((mod_name, name)) or type(name, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, mod_name, mod)


def _imports_from_launch(launch_file: Path) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for node in ast.walk(ast.parse(launch_file.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in ("launch", "launch_ros"):
            out.setdefault(node.module, set()).update(a.name for a in node.names)
        elif isinstance(node, ast.Import):
            assert not any(a.name.split(".")[0] in ("launch", "launch_ros") for a in node.names), \
                f"{launch_file.name}: use `from launch... import Name`"
    return out


def _run_launch_file(launch_file: Path, monkeypatch, values: dict[str, str]) -> list[_Recorded]:
    """Execute a launch file against the doubles; returns the actions its OpaqueFunctions made."""
    _install_launch_doubles(monkeypatch, values)
    _Recorded.made.clear()
    namespace: dict = {"__name__": "launch_file", "__file__": str(launch_file)}
    exec(compile(launch_file.read_text(), str(launch_file), "exec"), namespace)
    namespace["generate_launch_description"]()
    actions: list[_Recorded] = []
    for op in [r for r in _Recorded.made if type(r).__name__ == "OpaqueFunction"]:
        actions += op.kwargs["function"](object())
    return actions


def _named(items, kind: str) -> list[_Recorded]:
    return [r for r in items if type(r).__name__ == kind]


@pytest.mark.parametrize("launch_file", sorted(LAUNCH_DIR.glob("*.launch.py")), ids=lambda p: p.name)
def test_launch_files_use_only_the_jazzy_launch_api(launch_file):
    for module, names in _imports_from_launch(launch_file).items():
        assert module in JAZZY_LAUNCH_API, f"{launch_file.name}: imports from unknown module {module}"
        assert names <= JAZZY_LAUNCH_API[module], f"{launch_file.name}: {sorted(names - JAZZY_LAUNCH_API[module])}"


@pytest.mark.parametrize("launch_file", sorted(LAUNCH_DIR.glob("*.launch.py")), ids=lambda p: p.name)
@pytest.mark.parametrize("mode", ["sim", "teleop", "hardware"])
def test_launch_file_structure_names_only_existing_executables_and_files(launch_file, mode, monkeypatch):
    ast.parse(launch_file.read_text())  # valid Python for a real install
    _run_launch_file(launch_file, monkeypatch, {"mode": mode, "hosts": "robot,operator", "joystick": "true"})
    nodes = [r.kwargs for r in _named(_Recorded.made, "Node")]
    assert nodes, f"{launch_file.name} starts no node in mode {mode}"
    expected = {p.node_name for p in load_system(SYSTEM).select(mode, conditions={"joystick": True})}
    assert {n["name"] for n in nodes} == expected, "the launch file and the bringup must start the same graph"
    for n in nodes:
        exe = Path(get_package_prefix(n["package"])) / "lib" / n["package"] / n["executable"]
        assert exe.is_file(), f"{n['name']}: {exe} missing"
        for p in n["parameters"]:
            if isinstance(p, str):
                assert Path(p).is_file(), f"{n['name']}: parameter file {p} missing"


LAUNCH = LAUNCH_DIR / "b2p2.launch.py"


def _graph(monkeypatch, mode: str, hosts: str = "robot,operator") -> dict[str, _Recorded]:
    actions = _run_launch_file(LAUNCH, monkeypatch, {"mode": mode, "hosts": hosts, "joystick": "true",
                                                     "run_dir": "/tmp/b2p2_run"})
    nodes = {n.kwargs["name"]: n for n in _named(actions, "Node")}
    nodes["<on shutdown>"] = _named(actions, "RegisterEventHandler")[0].args[0]
    return nodes


def _shutdown_only(on_exit) -> bool:
    return isinstance(on_exit, list) and len(on_exit) == 1 and type(on_exit[0]).__name__ == "Shutdown"


@pytest.mark.parametrize("mode", ["sim", "teleop", "hardware"])
def test_launch_file_structure_required_processes_end_the_launch(mode, monkeypatch):
    nodes = _graph(monkeypatch, mode)
    system = load_system(SYSTEM)
    for spec in system.select(mode, conditions={"joystick": True}):
        on_exit = nodes[spec.node_name].kwargs["on_exit"]
        if spec.until or spec.executable == "recorder":
            assert callable(on_exit), f"{spec.name}: the end of the run needs an on_exit handler"
        elif spec.required:
            assert _shutdown_only(on_exit), f"required {spec.name}: on_exit must be [Shutdown()], not {on_exit!r}"
        else:
            assert on_exit is None, f"{spec.name} is not required: its exit must not end the launch"
        assert nodes[spec.node_name].kwargs["additional_env"]["B2P2_RUN_DIR"] == "/tmp/b2p2_run"


@pytest.mark.parametrize("mode, hosts, expected", [
    ("sim", "robot,operator", "LOCALHOST"), ("teleop", "both", "LOCALHOST"), ("hardware", "both", "SUBNET"),
    ("sim", "robot", "SUBNET"), ("teleop", "operator", "SUBNET")])
def test_launch_file_structure_applies_the_bringups_dds_rule(mode, hosts, expected, monkeypatch):
    monkeypatch.setenv("ROS_LOCALHOST_ONLY", "1")
    actions = _run_launch_file(LAUNCH, monkeypatch, {"mode": mode, "hosts": hosts, "joystick": "true",
                                                     "run_dir": "/tmp/b2p2_run"})
    nodes = _named(actions, "Node")
    assert nodes
    for n in nodes:
        assert n.kwargs["additional_env"] == {"B2P2_RUN_DIR": "/tmp/b2p2_run",
                                              "ROS_DOMAIN_ID": os.environ["ROS_DOMAIN_ID"],
                                              "ROS_AUTOMATIC_DISCOVERY_RANGE": expected}, n.kwargs["name"]
    # ROS_LOCALHOST_ONLY (Jazzy still honours it over the range) is unset before any node starts.
    unset = _named(actions, "UnsetEnvironmentVariable")
    assert [u.kwargs["name"] for u in unset] == ["ROS_LOCALHOST_ONLY"]
    assert actions.index(unset[0]) < actions.index(nodes[0])
    said = [log.kwargs["msg"] for log in _named(actions, "LogInfo")]
    assert any(f"DDS domain {os.environ['ROS_DOMAIN_ID']} (ROS_DOMAIN_ID of the environment), discovery {expected}"
               in m for m in said), said
    assert any("ROS_LOCALHOST_ONLY=1 of the environment removed" in m for m in said), said
    assert any("DDS discovery open to the subnet" in m for m in said) == (expected == "SUBNET"), said


@pytest.mark.parametrize("mode", ["sim", "hardware"])
def test_launch_file_structure_runs_the_cpu_sets_processes_under_taskset(mode, monkeypatch):
    actions = _run_launch_file(LAUNCH, monkeypatch, {"mode": mode, "hosts": "both", "run_dir": "/tmp/b2p2_run"})
    system = load_system(SYSTEM)
    available = os.sched_getaffinity(0)
    for n in _named(actions, "Node"):
        spec = next(p for p in system.select(mode) if p.node_name == n.kwargs["name"])
        cpus = system.cpus(spec, mode, available)
        assert n.kwargs.get("prefix") == (f"taskset -c {','.join(map(str, cpus))}" if cpus else None), spec.name
    assert any("prefix" in n.kwargs for n in _named(actions, "Node")) == (mode == "hardware")


def test_launch_file_structure_domain_and_range_arguments_win(monkeypatch):
    actions = _run_launch_file(LAUNCH, monkeypatch, {"mode": "sim", "hosts": "both", "domain_id": "201",
                                                     "discovery_range": "subnet"})
    envs = {n.kwargs["name"]: n.kwargs["additional_env"] for n in _named(actions, "Node")}
    assert envs and all(e["ROS_DOMAIN_ID"] == "201" and e["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
                        for e in envs.values()), envs
    with pytest.raises(ValueError, match="domain id 500 outside"):
        _run_launch_file(LAUNCH, monkeypatch, {"mode": "sim", "hosts": "both", "domain_id": "500"})


def _analysis_cmd() -> list[str]:
    exe = Path(get_package_prefix("b2p2_control")) / "lib" / "b2p2_control" / "bag"
    assert exe.is_file()
    return [str(exe), "analyze", "/tmp/b2p2_run/bag", "-o", "/tmp/b2p2_run/analysis"]


def test_launch_file_structure_mission_end_stops_the_recorder_then_analyses_then_shuts_down(monkeypatch):
    nodes = _graph(monkeypatch, "sim")
    mission, recorder = nodes["climb_mission"], nodes["recorder"]
    # The recorder dying mid-run (not required) ends nothing.
    # climb_mission (until: true) exits: the recorder is stopped (SIGINT: the bag closes), nothing else yet.
    first = mission.kwargs["on_exit"](_Exited(0), object())
    assert not _named(first, "Shutdown") and not _named(first, "ExecuteProcess"), first
    stops = [e.kwargs["event"] for e in _named(first, "EmitEvent")]
    assert len(stops) == 1 and type(stops[0]).__name__ == "ShutdownProcess"
    assert stops[0].kwargs["process_matcher"].target is recorder
    assert any("climb_mission finished (0)" in log.kwargs["msg"] for log in _named(first, "LogInfo"))
    assert mission.kwargs["on_exit"](_Exited(0), object()) is None  # one ending only
    # The recorder exits: the analysis of the run's bag starts, and its exit shuts the launch down.
    then = recorder.kwargs["on_exit"](_Exited(0), object())
    analysis = _named(then, "ExecuteProcess")
    assert len(analysis) == 1 and analysis[0].kwargs["cmd"] == _analysis_cmd()
    assert analysis[0].kwargs["output"] == "screen"  # the summary on the screen
    assert _shutdown_only(analysis[0].kwargs["on_exit"]), analysis[0].kwargs["on_exit"]
    assert not _named(then, "Shutdown")
    # The shutdown that follows has nothing more to say.
    assert nodes["<on shutdown>"].kwargs["on_shutdown"](object(), object()) is None


def test_launch_file_structure_mission_end_with_the_recorder_gone_analyses_at_once(monkeypatch):
    nodes = _graph(monkeypatch, "sim")
    assert nodes["recorder"].kwargs["on_exit"](_Exited(1), object()) is None  # not required: goes on
    actions = nodes["climb_mission"].kwargs["on_exit"](_Exited(-11), object())
    assert any("climb_mission finished (-11 (SIGSEGV))" in log.kwargs["msg"] for log in _named(actions, "LogInfo"))
    assert not _named(actions, "EmitEvent")
    assert [a.kwargs["cmd"] for a in _named(actions, "ExecuteProcess")] == [_analysis_cmd()]


class _ShuttingDown:
    """Double of a LaunchContext after a Shutdown event (Ctrl-C)."""

    is_shutdown = True


def test_launch_file_structure_interrupted_run_tells_how_to_analyse(monkeypatch):
    nodes = _graph(monkeypatch, "teleop")  # no until process: the run ends by Ctrl-C
    assert "climb_mission" not in nodes
    said = nodes["<on shutdown>"].kwargs["on_shutdown"](object(), _ShuttingDown())
    assert len(said) == 1 and " ".join(_analysis_cmd()) in said[0].kwargs["msg"]
    assert nodes["recorder"].kwargs["on_exit"](_Exited(0), _ShuttingDown()) is None


def test_launch_file_structure_ctrl_c_during_a_mission_starts_nothing(monkeypatch):
    nodes = _graph(monkeypatch, "sim")
    # Ctrl-C: every process exits at once; launch starts no process any more, so nothing is tried
    assert nodes["climb_mission"].kwargs["on_exit"](_Exited(-2), _ShuttingDown()) is None
    assert nodes["recorder"].kwargs["on_exit"](_Exited(0), _ShuttingDown()) is None
    said = nodes["<on shutdown>"].kwargs["on_shutdown"](object(), _ShuttingDown())
    assert len(said) == 1 and "final steps not run" in said[0].kwargs["msg"]


def test_launch_file_structure_without_the_recorder_shuts_down_at_the_mission_end(monkeypatch, tmp_path):
    system = tmp_path / "system.yaml"
    system.write_text(yaml.safe_dump({
        "modes": ["sim"],
        "processes": [{"name": "b2p2_sim", "package": "b2p2_sim", "executable": "sim", "required": True},
                      {"name": "climb_mission", "package": "b2p2_control", "until": True}],
        "finally": [{"package": "b2p2_control", "executable": "bag", "args": ["analyze", "${bag_dir}"]}]}))
    actions = _run_launch_file(LAUNCH, monkeypatch, {"mode": "sim", "hosts": "robot", "system": str(system)})
    nodes = {n.kwargs["name"]: n for n in _named(actions, "Node")}
    assert set(nodes) == {"b2p2_sim", "climb_mission"}
    assert _shutdown_only(nodes["b2p2_sim"].kwargs["on_exit"])
    out = nodes["climb_mission"].kwargs["on_exit"](_Exited(0), object())
    assert _named(out, "Shutdown") and not _named(out, "ExecuteProcess"), out  # no bag: no analysis
