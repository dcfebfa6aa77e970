"""Helpers shared by the driver nodes (sensor_board_driver, motor_driver, joy_driver, joint_plant)."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue


def diag_status(name: str, hardware_id: str, level: int | bytes, message: str, values: dict[str, Any]) -> Any:
    """A DiagnosticStatus; ``level`` an int 0..3 or DiagnosticStatus.OK/WARN/ERROR/STALE."""
    lv = level if isinstance(level, bytes) else bytes([int(level)])
    return DiagnosticStatus(level=lv, name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
