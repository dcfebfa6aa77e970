"""The climber's runtime logic (the node's ClimberCore) drives the pybullet simulator."""

from __future__ import annotations

import pytest

pytest.importorskip("pybullet")

from b2p2_core.climbing.artifact import default_weights_path, load_weights  # noqa: E402
from b2p2_core.climbing.pybullet_eval import run_stair  # noqa: E402
from b2p2_core.stairs import parse_stair_spec  # noqa: E402


def test_shipped_network_climbs_low_steps_in_pybullet():
    w, spec, _ = load_weights(default_weights_path())
    out = run_stair(w, spec, parse_stair_spec("2x0.10x0.30"), timeout=40.0)
    assert out.success and not out.tipped, out
    assert out.steps_climbed == 2


def test_heading_kept_in_a_stairwell_from_a_skewed_start():
    # Started 8 deg off the stair's axis, the climber squares up from the walls and the roll
    # (its own sensors only: the ground truth only judges). Without heading keeping the
    # robot drifts towards a wall.
    import math

    from b2p2_core.climbing.heading import HeadingConfig
    from b2p2_core.robot import load_robot

    w, spec, _ = load_weights(default_weights_path())
    stair = parse_stair_spec("3x0.15x0.30")
    kept = run_stair(w, spec, stair, timeout=60.0, start_yaw=math.radians(8.0))
    off = HeadingConfig.for_robot(load_robot(), psi_gain=0.0, offset_gain=0.0, roll_gain=0.0)
    drifting = run_stair(w, spec, stair, timeout=60.0, start_yaw=math.radians(8.0), heading=off)
    assert kept.success and not kept.tipped, kept
    assert kept.max_offset < 0.15, kept
    assert drifting.max_offset > kept.max_offset + 0.05, (drifting.max_offset, kept.max_offset)
