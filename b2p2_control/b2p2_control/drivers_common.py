"""Helpers shared by the driver nodes (sensor_board_driver, motor_driver, joy_driver, teleop)."""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def declare(node: Any, name: str, default: Any, description: str, lo: float | None = None, hi: float | None = None,
            read_only: bool = False, dynamic_typing: bool = False) -> Any:
    """Declare a parameter with a descriptor (and a range for numbers); returns its value."""
    d = ParameterDescriptor(description=description, read_only=read_only, dynamic_typing=dynamic_typing)
    if lo is not None and hi is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        elif isinstance(default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    if isinstance(default, list) and not default:
        raise ValueError("empty list defaults need a type; give a non-empty default")
    return node.declare_parameter(name, default, d).value


def diag_status(name: str, hardware_id: str, level: int | bytes, message: str, values: dict[str, Any]) -> Any:
    """A DiagnosticStatus; ``level`` an int 0..3 or DiagnosticStatus.OK/WARN/ERROR/STALE."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    lv = level if isinstance(level, bytes) else bytes([int(level)])
    return DiagnosticStatus(level=lv, name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
