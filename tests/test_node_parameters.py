"""Each node's parameter table is the one source of its defaults: the shipped YAML and the
core dataclass agree with it (the nodes that declare from a table: PARAMETERS, name ->
(default, description, range or None))."""

from __future__ import annotations

import dataclasses
import importlib
import math
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rclpy")

from b2p2_control.parameters import flat_parameters  # noqa: E402
from b2p2_core.climbing.controller import ClimberConfig  # noqa: E402
from b2p2_core.climbing.heading import HeadingConfig  # noqa: E402
from b2p2_core.servo import MODE_RELAXED, MODE_TENSIONED, ServoConfig  # noqa: E402
from b2p2_core.teleop import TeleopConfig  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TABLES = {  # node: (module with PARAMETERS, shipped YAMLs, core dataclass or None)
    "tension_servo": ("b2p2_control.nodes.tension_servo", ROOT / "b2p2_control/config/tension_servo.yaml", ServoConfig),
    "stair_climber": ("b2p2_control.nodes.stair_climber", ROOT / "b2p2_control/config/stair_climber.yaml",
                      ClimberConfig),
    "joint_plant": ("b2p2_control.nodes.joint_plant", ROOT / "b2p2_control/config/joint_plant.yaml", None),
    "planner": ("b2p2_planning.nodes.planner", ROOT / "b2p2_planning/config/planner.yaml", None),
    "joy_driver": ("b2p2_control.nodes.joy_driver", ROOT / "b2p2_control/config/joy_driver.yaml", None),
    "motor_driver": ("b2p2_control.nodes.motor_driver", ROOT / "b2p2_control/config/motor_driver.yaml", None),
    "sensor_board_driver": ("b2p2_control.nodes.sensor_board_driver",
                            ROOT / "b2p2_control/config/sensor_board_driver.yaml", None),
    "b2p2_sim": ("b2p2_sim.sim_node", ROOT / "b2p2_sim/config/sim.yaml", None),
    "recorder": ("b2p2_control.nodes.recorder", ROOT / "b2p2_control/config/recorder.yaml", None),
    "teleop": ("b2p2_control.nodes.teleop", [ROOT / "b2p2_control/config/teleop_ps4.yaml",
                                             ROOT / "b2p2_control/config/teleop_xbox.yaml"], TeleopConfig),
}
#: parameters declared alone (their defaults come from the robot description), not in the table
COMPUTED = {"motor_driver": {"joint_names", "ports", "counts_per_unit"}}
#: parameters rclpy declares itself
BUILTIN = {"use_sim_time"}
#: how a node parameter maps onto its core dataclass field, where the two differ
TO_CORE = {"initial_mode": ("initial_mode", {"tensioned": MODE_TENSIONED, "relaxed": MODE_RELAXED}.__getitem__)}


def _table(node: str) -> dict:
    return importlib.import_module(TABLES[node][0]).PARAMETERS


def _yamls(node: str) -> list[Path]:
    files = TABLES[node][1]
    return files if isinstance(files, list) else [files]


def _core_name(name: str):
    """(field name, conversion) of node parameter ``name`` in the core dataclass."""
    if name in TO_CORE:
        return TO_CORE[name]
    if "." in name:  # teleop_twist_joy's dotted names: TeleopConfig's field has an underscore
        return name.replace(".", "_"), lambda v: v
    if name.endswith("_deg"):
        return name[: -len("_deg")], math.radians
    return name, lambda v: v


@pytest.mark.parametrize("node", sorted(TABLES))
def test_the_shipped_yaml_sets_only_declared_parameters_of_their_type_in_range(node):
    table = _table(node)
    for path in _yamls(node):
        doc = yaml.safe_load(path.read_text())
        values = flat_parameters((doc.get(node) or doc["/**"])["ros__parameters"])
        assert values, f"{path} sets nothing"
        for name, value in values.items():
            if name in BUILTIN or name in COMPUTED.get(node, ()):
                continue
            assert name in table, f"{path.name}: {name!r} is not a parameter of {node}"
            default, description, rng = table[name]
            assert description.strip(), f"{node}.{name} has no description"
            kind = float if isinstance(default, float) else type(default)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) if kind is float \
                else isinstance(value, kind)
            assert ok, f"{path.name}: {node}.{name}: {value!r} is not a {kind.__name__} like its default {default!r}"
            if rng is not None:
                assert rng[0] <= value <= rng[1], f"{path.name}: {node}.{name} = {value} outside {rng}"


@pytest.mark.parametrize("node", sorted(TABLES))
def test_every_default_of_the_table_lies_in_its_range(node):
    for name, (default, description, rng) in _table(node).items():
        assert description.strip(), f"{node}.{name} has no description"
        if rng is not None:
            assert rng[0] <= default <= rng[1], f"{node}.{name}: default {default} outside {rng}"


@pytest.mark.parametrize("node", [n for n, (_, _, core) in TABLES.items() if core is not None])
def test_the_core_dataclass_defaults_are_the_tables(node):
    """Where a node parameter sets a field of the core's configuration, both defaults agree
    (names ending in _deg are degrees of a field in rad)."""
    core = TABLES[node][2]
    fields = {f.name: f.default for f in dataclasses.fields(core) if f.default is not dataclasses.MISSING}
    shared = 0
    for name, (default, _, _) in _table(node).items():
        field, convert = _core_name(name)
        if field in fields:
            shared += 1
            got, want = convert(default), fields[field]
            got = tuple(got) if isinstance(got, list) else got  # a list parameter is a tuple field
            same = got == pytest.approx(want, rel=1e-12, abs=0.0) if isinstance(want, float) else got == want
            assert same, f"{node}.{name} = {default!r} but {core.__name__}.{field} = {want!r}"
    assert shared >= 8, f"{node}: only {shared} parameters map onto {core.__name__}"


def test_the_climbers_heading_parameters_are_the_heading_configs_defaults():
    table = _table("stair_climber")
    core = HeadingConfig()
    pairs = {"heading_psi_gain": core.psi_gain, "heading_offset_gain": core.offset_gain,
             "heading_roll_gain": core.roll_gain, "max_turn_rate": core.max_turn_rate}
    for name, value in pairs.items():
        assert table[name][0] == value, f"stair_climber.{name} = {table[name][0]}, HeadingConfig: {value}"


def test_teleops_table_is_every_field_of_teleop_config_and_the_nodes_own_three():
    from b2p2_control.nodes.teleop import NODE_ONLY

    names = {_core_name(name)[0] for name in _table("teleop")} - set(NODE_ONLY)
    assert names == {f.name for f in dataclasses.fields(TeleopConfig)}


@pytest.mark.parametrize("spec", [
    {"rate": {"description": "no default"}},
    {"rate": {"default": 1.0, "description": " "}},
    {"rate": {"default": 1.0, "description": "Hz", "rnage": [0, 2]}},
    {"rate": {"default": 1.0, "description": "Hz", "range": [2.0, 1.0]}},
    {"rate": {"default": 1.0, "description": "Hz", "range": [1.0]}},
    {"rate": 1.0},
    [],
])
def test_a_malformed_parameter_spec_is_refused_naming_the_entry(spec):
    from b2p2_control.parameters import table_from_spec

    with pytest.raises(ValueError, match="rate" if isinstance(spec, dict) else "mapping"):
        table_from_spec(spec, "test.parameters.yaml")


def test_a_parameter_spec_gives_the_table():
    from b2p2_control.parameters import table_from_spec

    table = table_from_spec({"rate": {"default": 20.0, "description": "Hz", "range": [1.0, 200.0]},
                             "name": {"default": "x", "description": "a name"}})
    assert table == {"rate": (20.0, "Hz", (1.0, 200.0)), "name": ("x", "a name", None)}
