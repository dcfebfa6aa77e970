"""The riser-height limit of the quasi-static model is the model's, not the controller's.

Findings behind the grid / random-stair figures (see b2p2_control/doc/stair_climbing.md,
"Limits"): with a rigid belly (``hug_max_depth = 0``) and the default CoG calibration (the
robot YAML's model_calibration, chassis CoG +0.10 / -0.03 m), no theta(d, beta) posture policy
of a broad family gets over a 0.22 m riser from a flat (it rears up with the rear pulley
driving along the floor until the safety margin, the CoG staying just behind the nosing), while
0.215 m is crossed; moving the chassis CoG further forward raises the limit. The slack belly of
relaxed mode (the nosing pressed into the belly span, thesis §3.1.2.1) is what gets the same
family over 0.25 m.
"""

from __future__ import annotations

import itertools

import numpy as np

from b2p2_core.climbing.model import Calibration, PlanarRobot
from b2p2_core.climbing.simulator import simulate
from b2p2_core.climbing.stairsets import StairBatch
from b2p2_core.stairs import parse_stair_spec


class _PosturePolicies:
    """Row i: front to A within D of a step, then theta = max(T - beta, 0) once beta > 5 deg + B."""

    takes_rows = True

    def __init__(self, params: np.ndarray) -> None:
        self.p = params

    def __call__(self, d, b, th, rows):
        p = self.p[rows]
        approach = np.where(d < p[:, 1], p[:, 0], 0.0)
        climbing = np.maximum(p[:, 2] - b, 0.0)
        return np.where(b >= np.radians(5.0) + p[:, 3], climbing, approach)


def _run(model: PlanarRobot, rises: tuple[float, ...]) -> np.ndarray:
    variants = list(itertools.product([20, 40, 60], [0.5, 0.7], [0, 30, 50], [0, 15]))
    params = np.array([(np.radians(a), dd, np.radians(t), np.radians(bb)) for a, dd, t, bb in variants])
    stairs = [parse_stair_spec(f"2x{r:.2f}x0.25") for r in rises]
    batch = StairBatch.from_stairs(stairs * len(variants))
    res = simulate(_PosturePolicies(np.repeat(params, len(stairs), 0)), batch, model, noise_seeds=None)
    return res.success.reshape(len(variants), len(stairs))


RIGID = Calibration(hug_max_depth=0.0)


def test_rigid_belly_no_posture_policy_crosses_a_022_riser_with_the_default_calibration():
    ok = _run(PlanarRobot.from_robot(calibration=RIGID), (0.215, 0.22, 0.25))
    assert ok[:, 0].any(), "some policy of the family climbs 0.215 m risers"
    assert not ok[:, 1:].any(), "none gets over 0.22 m: the limit is the model's"


def test_rigid_belly_a_more_forward_cog_raises_the_riser_limit():
    fwd = PlanarRobot.from_robot(calibration=Calibration(chassis_cog_offset=(0.12, -0.03), hug_max_depth=0.0))
    ok = _run(fwd, (0.22,))
    assert ok[:, 0].any()


def test_the_slack_belly_gets_the_same_policies_over_025_risers():
    ok = _run(PlanarRobot.from_robot(), (0.22, 0.25))
    assert ok[:, 0].sum() > 5 and ok[:, 1].sum() > 5, ok.sum(0)
