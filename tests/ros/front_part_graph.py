"""The processes that move the front part to a planned posture: joint_plant (the simulated
joints), tension_servo (shipped parameters) and the planner (b2p2 precomputed, its cache in
``cache_dir``); what a posture test adds is the node that asks for the posture."""

from __future__ import annotations

from pathlib import Path

from ros_harness import ROOT, installed_executable

CONFIG = ROOT / "b2p2_control" / "config"


def start_front_part_graph(processes, cache_dir: Path) -> None:
    exe = installed_executable
    processes.start([exe("b2p2_control", "joint_plant")], name="joint_plant")
    processes.start([exe("b2p2_control", "tension_servo"), "--ros-args", "--params-file",
                     str(CONFIG / "tension_servo.yaml")], name="tension_servo")
    processes.start([exe("b2p2_planning", "planner"), "--ros-args", "-p", "precompute:=b2p2",
                     "-p", f"cache_dir:={cache_dir}"], name="planner")


def assert_perimeter_in_band(states: list) -> None:
    """Every measured perimeter of the servo's front_part/state messages inside the band: NaN
    only before the first joint feedback (however long the start-up takes), never after it;
    and the servo counted no violation."""
    import math

    first = next(k for k, s in enumerate(states) if math.isfinite(s.perimeter))
    measured = states[first:]
    lost = [k for k, s in enumerate(measured) if not math.isfinite(s.perimeter)]
    assert not lost, f"{len(lost)} of {len(measured)} states after the first joint feedback have no perimeter"
    outside = [(k, s.perimeter, s.theta_measured, s.elongation_measured, s.mode)
               for k, s in enumerate(measured) if not s.perimeter_min <= s.perimeter <= s.perimeter_max]
    assert not outside, (len(measured), outside[:5])
    assert states[-1].violations == 0
