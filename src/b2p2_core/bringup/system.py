"""The declarative system file: which processes make up B2P2 in each mode.

YAML layout::

    modes: [sim, teleop, hardware]          # the modes this file knows
    subnet_modes: [hardware]                 # modes whose DDS discovery is open to the subnet (default:
                                             # hardware, if known); the others stay on this host (dds.py)
    defaults: {use_sim_time: true}           # ROS parameters given to every node (per mode below)
    mode_defaults:
      sim: {use_sim_time: true}
      hardware: {use_sim_time: false}
    processes:
      - name: tension_servo                  # unique; also the node name
        package: b2p2_control
        executable: tension_servo
        modes: [sim, teleop, hardware]       # default: all modes
        host: robot                          # robot | operator (two-host set-ups)
        params_files: [b2p2_control/config/tension_servo.yaml]   # package-relative: <pkg>/config/...
        parameters: {rate: 100.0}            # inline ROS parameters (after the files)
        args: []                             # plain CLI arguments before --ros-args
        remappings: {cmd_vel: cmd_vel}
        required: true                       # if it dies, the whole system stops
        when: joystick                       # optional condition, evaluated by the caller
        ready_log: "ready"                   # optional: a line in its output that means ready
        node: tension_servo                  # optional ROS node name (default: name)
        until: false                         # true: the system ends when this process exits
        cpu_set: control                     # optional: runs on the CPUs of cpu_sets.control (per mode)
    cpu_sets:                                # CPUs by set and mode: indexes into the CPUs the bringup
      control: {hardware: [-1]}              # may use, negative from the last; a mode not listed: any CPU
    variables: {world: thesis_real}          # ${name} in args/parameters; the caller adds run_dir, bag_dir
    finally:                                 # commands run after everything stopped (e.g. analysis)
      - {package: b2p2_control, executable: bag, args: [analyze, "${bag_dir}"]}

Parameter files are written ``<package>/config/<file>`` and resolved against the
package's installed share directory (``share/<package>/config/<file>``), so the same
file serves this environment, ``ros2 run`` and the launch files.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

HOSTS = ("robot", "operator")


@dataclass(frozen=True)
class ProcessSpec:
    """One process of the system."""

    name: str
    package: str
    executable: str
    modes: tuple[str, ...]
    host: str = "robot"
    params_files: tuple[str, ...] = ()
    parameters: Mapping[str, Any] = field(default_factory=dict)
    args: tuple[str, ...] = ()
    remappings: Mapping[str, str] = field(default_factory=dict)
    required: bool = False
    when: str = ""
    ready_log: str = ""
    until: bool = False  # the system ends when this process exits (its code is the system's)
    node: str = ""  # ROS node name (default: the process name); keys its parameter-file section
    cpu_set: str = ""  # a key of the system's cpu_sets: the CPUs it runs on, per mode ("": any)

    @property
    def node_name(self) -> str:
        return self.node or self.name


@dataclass(frozen=True)
class SystemSpec:
    """The whole system file."""

    modes: tuple[str, ...]
    processes: tuple[ProcessSpec, ...]
    mode_parameters: Mapping[str, Mapping[str, Any]]
    variables: Mapping[str, str] = field(default_factory=dict)
    finally_steps: tuple[ProcessSpec, ...] = ()
    source: str = ""
    subnet_modes: tuple[str, ...] = ("hardware",)  # modes whose DDS discovery is open to the subnet
    cpu_sets: Mapping[str, Mapping[str, tuple[int, ...]]] = field(default_factory=dict)  # set -> mode -> indexes

    def cpus(self, spec: ProcessSpec, mode: str, available: Collection[int]) -> tuple[int, ...]:
        """The CPUs ``spec`` runs on in ``mode``: its cpu set's indexes into ``available`` (the
        CPUs the caller may use; negative indexes count from the last); () = any CPU.
        ValueError when an index is beyond the CPUs available."""
        indexes = self.cpu_sets.get(spec.cpu_set, {}).get(mode, ()) if spec.cpu_set else ()
        cpus = sorted(available)
        for k in indexes:
            if not -len(cpus) <= k < len(cpus):
                raise ValueError(f"cpu set {spec.cpu_set!r} of {spec.name} in {mode} mode names CPU index {k}, "
                                 f"but {len(cpus)} CPU(s) are available ({','.join(map(str, cpus))})")
        return tuple(sorted({cpus[k] for k in indexes}))

    def select(self, mode: str, hosts: Sequence[str] = HOSTS,
               conditions: Mapping[str, bool] | None = None) -> list[ProcessSpec]:
        """Processes of ``mode`` on ``hosts`` whose ``when`` condition holds."""
        if mode not in self.modes:
            raise ValueError(f"unknown mode {mode!r}; the system file knows {', '.join(self.modes)}")
        cond = dict(conditions or {})
        out = []
        for p in self.processes:
            if mode in p.modes and p.host in hosts and (not p.when or cond.get(p.when, False)):
                out.append(p)
        return out


def parse_hosts(text: str) -> list[str]:
    """``robot``, ``operator``, ``robot,operator`` or ``both`` -> the hosts' list; ValueError otherwise."""
    hosts: list[str] = []
    for h in (x.strip() for x in str(text).split(",")):
        for name in (HOSTS if h == "both" else (h,) if h else ()):
            if name not in HOSTS:
                raise ValueError(f"unknown host {name!r}; hosts are {', '.join(HOSTS)} or both")
            if name not in hosts:
                hosts.append(name)
    if not hosts:
        raise ValueError(f"no host given; hosts are {', '.join(HOSTS)} or both")
    return hosts


def _tuple(v: Any) -> tuple[str, ...]:
    if v is None:
        return ()
    if isinstance(v, (str, bytes)):
        return (str(v),)
    return tuple(str(x) for x in v)


def system_from_mapping(data: Mapping[str, Any], source: str = "") -> SystemSpec:
    """Parse and check a system file's content."""
    modes = _tuple(data.get("modes"))
    if not modes:
        raise ValueError("system file: 'modes' must list at least one mode")
    cpu_sets = _cpu_sets(data, modes)
    procs = []
    seen: set[str] = set()
    for i, item in enumerate(data.get("processes") or []):
        try:
            name = str(item["name"])
            spec = ProcessSpec(
                name=name,
                package=str(item["package"]),
                executable=str(item.get("executable", name)),
                modes=_tuple(item.get("modes")) or modes,
                host=str(item.get("host", "robot")),
                params_files=_tuple(item.get("params_files")),
                parameters=dict(item.get("parameters") or {}),
                args=_tuple(item.get("args")),
                remappings={str(k): str(v) for k, v in (item.get("remappings") or {}).items()},
                required=bool(item.get("required", False)),
                when=str(item.get("when", "")),
                ready_log=str(item.get("ready_log", "")),
                until=bool(item.get("until", False)),
                node=str(item.get("node", "")),
                cpu_set=str(item.get("cpu_set", "")),
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"system file: process #{i}: missing or bad field {exc}") from exc
        if name in seen:
            raise ValueError(f"system file: duplicate process name {name!r}")
        bad = set(spec.modes) - set(modes)
        if bad:
            raise ValueError(f"system file: process {name!r} names unknown modes {sorted(bad)}")
        if spec.host not in HOSTS:
            raise ValueError(f"system file: process {name!r}: host must be one of {HOSTS}")
        if spec.cpu_set and spec.cpu_set not in cpu_sets:
            raise ValueError(f"system file: process {name!r}: cpu_set {spec.cpu_set!r} is not in cpu_sets")
        seen.add(name)
        procs.append(spec)
    mode_params = {m: dict((data.get("mode_defaults") or {}).get(m) or {}) for m in modes}
    common = dict(data.get("defaults") or {})
    mode_params = {m: {**common, **v} for m, v in mode_params.items()}
    finals = []
    for i, item in enumerate(data.get("finally") or []):
        finals.append(ProcessSpec(name=str(item.get("name", f"finally_{i}")), package=str(item["package"]),
                                  executable=str(item["executable"]), modes=_tuple(item.get("modes")) or modes,
                                  host=str(item.get("host", "robot")), args=_tuple(item.get("args"))))
    variables = {str(k): str(v) for k, v in (data.get("variables") or {}).items()}
    return SystemSpec(modes=modes, processes=tuple(procs), mode_parameters=mode_params, variables=variables,
                      finally_steps=tuple(finals), source=source, subnet_modes=_subnet_modes(data, modes),
                      cpu_sets=cpu_sets)


def taskset_prefix(cpus: Collection[int]) -> str:
    """``taskset -c 1,2`` (util-linux): the command prefix that runs a process on ``cpus``."""
    return "taskset -c " + ",".join(map(str, sorted(cpus)))


def _cpu_sets(data: Mapping[str, Any], modes: tuple[str, ...]) -> dict[str, dict[str, tuple[int, ...]]]:
    """The ``cpu_sets`` key: {set: {mode: CPU indexes}}; an index may be given alone."""
    out: dict[str, dict[str, tuple[int, ...]]] = {}
    for name, by_mode in (data.get("cpu_sets") or {}).items():
        if not isinstance(by_mode, Mapping):
            raise ValueError(f"system file: cpu_sets.{name} must map modes to CPU indexes")
        bad = set(by_mode) - set(modes)
        if bad:
            raise ValueError(f"system file: cpu_sets.{name} names unknown modes {sorted(bad)}")
        out[str(name)] = {}
        for mode, indexes in by_mode.items():
            items = indexes if isinstance(indexes, (list, tuple)) else [indexes]
            if not items or not all(isinstance(k, int) and not isinstance(k, bool) for k in items):
                raise ValueError(f"system file: cpu_sets.{name}.{mode} must be CPU indexes (integers), "
                                 f"got {indexes!r}")
            out[str(name)][str(mode)] = tuple(items)
    return out


def _subnet_modes(data: Mapping[str, Any], modes: tuple[str, ...]) -> tuple[str, ...]:
    """The ``subnet_modes`` key; absent: ``hardware`` if the file knows that mode."""
    if "subnet_modes" not in data:
        return tuple(m for m in ("hardware",) if m in modes)
    chosen = _tuple(data.get("subnet_modes"))
    bad = set(chosen) - set(modes)
    if bad:
        raise ValueError(f"system file: subnet_modes names unknown modes {sorted(bad)}")
    return chosen


def load_system(path: str | os.PathLike[str]) -> SystemSpec:
    """Read a system file."""
    with open(path, encoding="utf-8") as fh:
        return system_from_mapping(yaml.safe_load(fh), source=str(path))


def resolve_package_file(ref: str, share_of: Callable[[str], Path]) -> Path:
    """``<package>/<relative path>`` → the installed file under share/<package>/."""
    pkg, _, rel = ref.partition("/")
    if not rel:
        raise ValueError(f"parameter file {ref!r} must be written <package>/<path>")
    return share_of(pkg) / rel


def substitute(value: Any, variables: Mapping[str, str]) -> Any:
    """Replace ``${name}`` in strings (recursively in lists) with ``variables[name]``."""
    if isinstance(value, str):
        out = value
        for k, v in variables.items():
            out = out.replace("${" + k + "}", str(v))
        if "${" in out:
            raise ValueError(f"unknown variable in {value!r}; known: {', '.join(sorted(variables))}")
        return out
    if isinstance(value, (list, tuple)):
        return [substitute(v, variables) for v in value]
    return value


def _param_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_param_value(x) for x in v) + "]"
    if isinstance(v, str):
        return v if v else "''"
    return repr(v) if isinstance(v, float) else str(v)


def ros_arguments(spec: ProcessSpec, mode_parameters: Mapping[str, Any], share_of: Callable[[str], Path],
                  extra_parameters: Mapping[str, Any] | None = None,
                  variables: Mapping[str, str] | None = None) -> list[str]:
    """The command-line arguments ``ros2 run`` would be given for this process."""
    var = dict(variables or {})
    argv = [str(substitute(a, var)) for a in spec.args] + ["--ros-args", "-r", f"__node:={spec.node_name}"]
    for ref in spec.params_files:
        argv += ["--params-file", str(resolve_package_file(substitute(ref, var), share_of))]
    merged = {**mode_parameters, **spec.parameters, **(extra_parameters or {})}
    for k, v in merged.items():
        argv += ["-p", f"{k}:={_param_value(substitute(v, var))}"]
    for src, dst in spec.remappings.items():
        argv += ["-r", f"{src}:={dst}"]
    return argv
