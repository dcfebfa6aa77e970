"""Where B2P2's URDF and robot YAML are installed (share/b2p2_description)."""

from __future__ import annotations

from pathlib import Path

from ament_index_python.packages import get_package_share_directory


def share() -> Path:
    """share/b2p2_description of the sourced workspace."""
    return Path(get_package_share_directory("b2p2_description"))


def urdf_path() -> Path:
    """The installed URDF."""
    return share() / "urdf" / "b2p2.urdf"


def robot_yaml_path() -> Path:
    """The installed robot YAML (what b2p2_core.robot.load_robot reads)."""
    return share() / "config" / "b2p2.yaml"
