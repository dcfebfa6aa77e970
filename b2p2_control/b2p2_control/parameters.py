"""Our nodes' parameters, declared one way: each with a description, numbers with a range.

A node with a fixed set of parameters keeps them in one table, ``PARAMETERS: ParameterTable``
(name -> (default, description, range or None)), written in its package's
``data/<node>.parameters.yaml`` (:func:`load_table`, the layout of generate_parameter_library's
YAML: ``name: {default, description, range: [lo, hi]}``), declared by :func:`declare_table` and
printed by ``--list-parameters`` (:func:`format_table`); tests/test_node_parameters.py checks
the shipped YAML and the core dataclass against that table. A parameter whose default is
computed (from the robot description, say) is declared alone by :func:`declare`.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from importlib import resources
from typing import Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

ParameterTable = dict[str, tuple[Any, str, tuple[float, float] | None]]


_SPEC_KEYS = {"default", "description", "range"}


def load_table(package: str, node: str) -> ParameterTable:
    """The parameter table of ``node``, from ``<package>/data/<node>.parameters.yaml`` (installed
    with the package)."""
    path = resources.files(package).joinpath("data").joinpath(f"{node}.parameters.yaml")  # a part at a time: Python 3.10
    return table_from_spec(yaml.safe_load(path.read_text(encoding="utf-8")), str(path))


def table_from_spec(spec: Any, source: str = "<spec>") -> ParameterTable:
    """A table from a parsed parameters YAML; a malformed entry raises ValueError naming it."""
    if not isinstance(spec, dict) or not spec:
        raise ValueError(f"{source}: not a mapping of parameters")
    table: ParameterTable = {}
    for name, entry in spec.items():
        if not isinstance(entry, dict) or "default" not in entry or not str(entry.get("description", "")).strip() \
                or set(entry) - _SPEC_KEYS:
            raise ValueError(f"{source}: {name!r} needs a default and a description (and at most a range)")
        rng = entry.get("range")
        if rng is not None and not (isinstance(rng, list) and len(rng) == 2 and rng[0] <= rng[1]):
            raise ValueError(f"{source}: {name!r}: range must be [lo, hi] with lo <= hi, got {rng!r}")
        table[name] = (entry["default"], str(entry["description"]), None if rng is None else (rng[0], rng[1]))
    return table


def flat_parameters(values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A parameter file's ``ros__parameters`` with nested names flattened as rclpy reads them
    (``axis_linear: {x: 1}`` is ``axis_linear.x``)."""
    out: dict[str, Any] = {}
    for k, v in values.items():
        if isinstance(v, dict):
            out.update(flat_parameters(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def descriptor(name: str, default: Any, description: str, lo: float | None = None, hi: float | None = None,
               read_only: bool = False, dynamic_typing: bool = False, constraints: str = "") -> ParameterDescriptor:
    """The descriptor of one parameter: a range for an int or float default (none for bool)."""
    d = ParameterDescriptor(name=name, description=description, read_only=read_only, dynamic_typing=dynamic_typing,
                            additional_constraints=constraints)
    if lo is not None and hi is not None and not isinstance(default, bool):
        if isinstance(default, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        elif isinstance(default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    return d


def declare(node: Any, name: str, default: Any, description: str, lo: float | None = None, hi: float | None = None,
            read_only: bool = False, dynamic_typing: bool = False, constraints: str = "") -> Any:
    """Declare one parameter of ``node`` with its descriptor; returns its value."""
    if isinstance(default, list) and not default:
        raise ValueError("empty list defaults need a type; give a non-empty default")
    d = descriptor(name, default, description, lo, hi, read_only, dynamic_typing, constraints)
    return node.declare_parameter(name, default, d).value


def declare_table(node: Any, table: ParameterTable, read_only: bool | Collection[str] = True,
                  constraints: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Declare every parameter of ``table``; ``read_only``: all of them (True), none (False)
    or those named. Returns name -> value."""
    values = {}
    for name, (default, description, rng) in table.items():
        ro = read_only if isinstance(read_only, bool) else name in read_only
        lo, hi = rng if rng is not None else (None, None)
        values[name] = declare(node, name, default, description, lo, hi, read_only=ro,
                               constraints=(constraints or {}).get(name, ""))
    return values


def format_table(table: ParameterTable) -> str:
    """``name = default  # description [lo, hi]``, one line per parameter (--list-parameters)."""
    return "\n".join(f"{name} = {default!r}  # {desc}" + (f" [{rng[0]}, {rng[1]}]" if rng else "")
                     for name, (default, desc, rng) in table.items())
