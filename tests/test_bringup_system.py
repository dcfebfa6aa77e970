"""The system file and the launch files name only executables and files that exist."""

from __future__ import annotations

import ast
import sys
import types
from pathlib import Path

import pytest

pytest.importorskip("ament_index_python")
from ament_index_python.packages import get_package_prefix, get_package_share_directory  # noqa: E402

from b2p2_core.bringup.system import load_system, ros_arguments, system_from_mapping  # noqa: E402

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


class _Recorded:
    """Test double for launch / launch_ros action classes (not installable here):
    records the keyword arguments the launch file gives them."""

    made: list["_Recorded"] = []

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs
        _Recorded.made.append(self)


def _install_launch_doubles(monkeypatch, values: dict[str, str]) -> None:
    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, _context):
            return values.get(self.name, "")

    mods = {
        "launch": types.ModuleType("launch"), "launch.actions": types.ModuleType("launch.actions"),
        "launch.substitutions": types.ModuleType("launch.substitutions"),
        "launch_ros": types.ModuleType("launch_ros"), "launch_ros.actions": types.ModuleType("launch_ros.actions"),
    }
    mods["launch"].LaunchDescription = type("LaunchDescription", (_Recorded,), {})
    mods["launch.actions"].DeclareLaunchArgument = type("DeclareLaunchArgument", (_Recorded,), {})
    mods["launch.actions"].OpaqueFunction = type("OpaqueFunction", (_Recorded,), {})
    mods["launch.substitutions"].LaunchConfiguration = LaunchConfiguration
    mods["launch_ros.actions"].Node = type("Node", (_Recorded,), {})
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)


@pytest.mark.parametrize("launch_file", sorted(LAUNCH_DIR.glob("*.launch.py")), ids=lambda p: p.name)
@pytest.mark.parametrize("mode", ["sim", "teleop", "hardware"])
def test_launch_files_name_only_existing_executables_and_files(launch_file, mode, monkeypatch):
    ast.parse(launch_file.read_text())  # valid Python for a real install
    _install_launch_doubles(monkeypatch, {"mode": mode, "hosts": "robot,operator", "joystick": "true"})
    _Recorded.made.clear()
    namespace: dict = {"__name__": "launch_file", "__file__": str(launch_file)}
    exec(compile(launch_file.read_text(), str(launch_file), "exec"), namespace)
    namespace["generate_launch_description"]()
    opaque = [r for r in _Recorded.made if type(r).__name__ == "OpaqueFunction"]
    for op in opaque:
        op.kwargs["function"](object())
    nodes = [r.kwargs for r in _Recorded.made if type(r).__name__ == "Node"]
    assert nodes, f"{launch_file.name} starts no node in mode {mode}"
    expected = {p.node_name for p in load_system(SYSTEM).select(mode, conditions={"joystick": True})}
    assert {n["name"] for n in nodes} == expected, "the launch file and the bringup must start the same graph"
    for n in nodes:
        exe = Path(get_package_prefix(n["package"])) / "lib" / n["package"] / n["executable"]
        assert exe.is_file(), f"{n['name']}: {exe} missing"
        for p in n["parameters"]:
            if isinstance(p, str):
                assert Path(p).is_file(), f"{n['name']}: parameter file {p} missing"
