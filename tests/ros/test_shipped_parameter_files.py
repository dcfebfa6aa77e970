"""Every shipped parameter file, loaded by its real node: each value it sets is a parameter
the node declares, and the node runs with exactly that value (a misspelt name would be
ignored by rclpy without a word; a value of the wrong type or out of range stops the node)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from ros_harness import installed_executable, spinning_node, wait_for

pytest.importorskip("rclpy")

from b2p2_control.parameters import flat_parameters  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
#: (package, executable, parameter file, node name, extra command-line arguments)
FILES = [
    ("b2p2_control", "motor_driver", "b2p2_control/config/motor_driver.yaml", "motor_driver", []),
    ("b2p2_control", "sensor_board_driver", "b2p2_control/config/sensor_board_driver.yaml", "sensor_board_driver", []),
    ("b2p2_control", "tension_servo", "b2p2_control/config/tension_servo.yaml", "tension_servo", []),
    ("b2p2_control", "stair_climber", "b2p2_control/config/stair_climber.yaml", "stair_climber", []),
    ("b2p2_control", "joint_plant", "b2p2_control/config/joint_plant.yaml", "joint_plant", []),
    ("b2p2_control", "joy_driver", "b2p2_control/config/joy_driver.yaml", "joy_driver", []),
    ("b2p2_control", "teleop", "b2p2_control/config/teleop_xbox.yaml", "teleop", []),
    ("b2p2_control", "teleop", "b2p2_control/config/teleop_ps4.yaml", "teleop", []),
    ("b2p2_control", "recorder", "b2p2_control/config/recorder.yaml", "recorder", ["--output", "{tmp}/bag"]),
    ("b2p2_planning", "planner", "b2p2_planning/config/planner.yaml", "planner", []),
    ("b2p2_sim", "sim", "b2p2_sim/config/sim.yaml", "b2p2_sim", ["--run-dir", "{tmp}/devices"]),
]
#: parameters the extra arguments above set instead of the file (the command line wins)
OVERRIDDEN = {("b2p2_sim", "run_dir")}


def _set_values(path: Path, node: str) -> dict:
    doc = yaml.safe_load(path.read_text())
    section = doc.get(node) or doc.get("/**")
    return flat_parameters(section["ros__parameters"])


def _same(got, want) -> bool:
    if isinstance(want, float) or isinstance(got, float):
        return math.isclose(float(got), float(want), rel_tol=1e-12, abs_tol=0.0)
    if isinstance(want, list):
        return len(got) == len(want) and all(_same(g, w) for g, w in zip(got, want))
    return got == want


def _rounds() -> list[list[tuple[int, tuple]]]:
    """FILES in rounds whose node names differ: the nodes run in the root namespace (a
    parameter file's ``node:`` key means /node), so two files of one node run one after the
    other."""
    rounds: list[list[tuple[int, tuple]]] = []
    for k, entry in enumerate(FILES):
        for r in rounds:
            if all(e[3] != entry[3] for _, e in r):
                r.append((k, entry))
                break
        else:
            rounds.append([(k, entry)])
    return rounds


def _check_round(entries, processes, tmp_path, client, spin) -> list[str]:
    from rcl_interfaces.srv import GetParameters, ListParameters
    from rclpy.parameter import parameter_value_to_python

    started = []
    for k, (pkg, exe, rel, node, extra) in entries:
        tmp = tmp_path / str(k)
        tmp.mkdir()
        argv = [installed_executable(pkg, exe), *(a.format(tmp=tmp) for a in extra), "--ros-args",
                "--params-file", str(ROOT / rel)]
        started.append((rel, node, processes.start(argv, name=f"{k}_{exe}")))
    failures = []
    for rel, node, _proc in started:
        lister = client.create_client(ListParameters, f"/{node}/list_parameters")
        getter = client.create_client(GetParameters, f"/{node}/get_parameters")
        wait_for(lambda: lister.service_is_ready() and getter.service_is_ready(), 60.0, spin,
                 f"/{node} parameter services ({rel})")
        fut = lister.call_async(ListParameters.Request())
        wait_for(fut.done, 30.0, spin, f"/{node} list_parameters")
        declared = set(fut.result().result.names)
        wanted = {n: v for n, v in _set_values(ROOT / rel, node).items() if (node, n) not in OVERRIDDEN}
        missing = sorted(set(wanted) - declared)
        if missing:
            failures.append(f"{rel}: {missing} not declared by {node}")
        else:
            fut = getter.call_async(GetParameters.Request(names=list(wanted)))
            wait_for(fut.done, 30.0, spin, f"/{node} get_parameters")
            for name, value in zip(wanted, fut.result().values):
                got = parameter_value_to_python(value)
                if not _same(got, wanted[name]):
                    failures.append(f"{rel}: {name} = {wanted[name]!r} in the file, {got!r} in the node")
        client.destroy_client(lister)
        client.destroy_client(getter)
    for _, _, proc in started:
        proc.stop()
    return failures


def test_every_shipped_parameter_file_sets_only_declared_parameters(processes, tmp_path):
    failures: list[str] = []
    with spinning_node("shipped_parameters_test") as (client, spin):
        for entries in _rounds():
            failures += _check_round(entries, processes, tmp_path, client, spin)
    assert not failures, "\n".join(failures)
