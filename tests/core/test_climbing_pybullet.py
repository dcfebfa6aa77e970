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
