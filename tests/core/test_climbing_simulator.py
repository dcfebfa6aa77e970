"""Quasi-static stair simulator: sanity gate, vectorisation, determinism, tip-over, calibration."""

from __future__ import annotations

import numpy as np
import pytest

from b2p2_core.climbing.model import Calibration, PlanarRobot, axles, lower_envelope
from b2p2_core.climbing.network import NetworkPolicy, hand_policy
from b2p2_core.climbing.simulator import SimConfig, simulate
from b2p2_core.climbing.stairsets import StairBatch, random_stairs, thesis_grid
from b2p2_core.stairs import NAMED_STAIRS, parse_stair_spec


def test_sanity_gate_hand_policy_climbs_thesis_real_and_training_stairs():
    stairs = [NAMED_STAIRS["thesis_real"], NAMED_STAIRS["thesis_training"]]
    res = simulate(hand_policy, StairBatch.from_stairs(stairs), noise_seeds=3)
    assert res.success.tolist() == [True, True]
    assert not res.tipped.any()
    assert res.steps_climbed.tolist() == [10, 9]
    # the chassis really climbs: the pitch goes well up on 0.20 m risers, not beyond the tip limit
    assert np.all(res.beta_max > np.radians(25)) and np.all(res.beta_max < np.radians(80))


def test_doing_nothing_does_not_climb_and_is_blocked_at_the_first_riser():
    res = simulate(lambda d, b, th: np.zeros_like(d), StairBatch.from_stairs([NAMED_STAIRS["thesis_real"]]))
    assert not res.success[0] and res.stuck[0] and res.steps_climbed[0] == 0


def test_plain_cog_cannot_cross_a_020_riser_the_calibration_can():
    st = StairBatch.from_stairs([NAMED_STAIRS["curb_020"]])
    plain = PlanarRobot.from_robot(calibration=Calibration(chassis_cog_offset=(0.0, 0.0)))
    res_plain = simulate(hand_policy, st, plain, noise_seeds=None)
    res_cal = simulate(hand_policy, st, noise_seeds=None)
    assert not res_plain.success[0]
    assert res_cal.success[0]


def test_pressing_the_front_part_down_on_a_high_step_tips_the_robot_over():
    # the front part bent far under the chassis line levers the chassis up: CoG behind the rear contact
    def press(d, b, th):
        return np.where(b > np.radians(5), -1.5, np.where(d < 0.7, np.radians(40), 0.0))
    st = StairBatch.from_stairs([parse_stair_spec("6x0.25x0.30")])
    res = simulate(press, st, cfg=SimConfig(abort_inclination=None), noise_seeds=None)
    assert res.tipped[0] and not res.success[0]
    # with the climber's safety layer (the node's 65 deg margin) it stops before that
    safe = simulate(press, st, noise_seeds=None)
    assert safe.aborted[0] and not safe.tipped[0] and not safe.success[0]


# Two trained networks that the simulator declared tipped over before it modelled the rock-back:
# balanced on one nosing, the CoG 0.3-2.3 cm behind it, the rear pulley 3-13 mm above the stair
# behind, at 41.7 and 62 deg of pitch (the settling's small rotations stalled short of that contact).
_TIPPED_AT_45 = [0.9810369074847564, 0.8688840315829862, -0.11710354384345234, 0.3855580254474457,
                 -0.2630064274956962, 0.02477422163304153, -0.37789241497007797, -0.97104086039368,
                 -0.03648535658136581, -0.6291996971954485, -0.62215553396053, 0.09327536132315686,
                 -0.18024816339551875, 0.47018564551240116, -0.32830785172720683]
_TIPPED_AT_62 = [-0.3154065879970298, -0.6029739109814893, 0.7779613160386929, 0.12446368445691403,
                 0.56416212087482, 0.5243433261207753, -0.469014739336977, -0.2246515760886214,
                 -0.934855300370778, -0.8140190798686648, -0.507501112158947, 0.42598726187584135,
                 0.1282641200357204, 0.8383799784757964, 0.6944930487218395]


def test_a_robot_balanced_on_a_nosing_rocks_back_onto_the_stair_instead_of_tipping():
    st = random_stairs(200, seed=424242)[79]  # 12 steps of about 0.20 x 0.30
    res = simulate(NetworkPolicy(np.array(_TIPPED_AT_45)), StairBatch.from_stairs([st]), noise_seeds=np.array([8079]))
    assert not res.tipped[0] and res.success[0] and res.beta_max[0] < np.radians(50)
    grid = thesis_grid()
    steep = grid[3]  # run 0.15 x rise 0.25, the 59 deg cell
    assert steep.name == "grid_run0.15_rise0.25"
    res = simulate(NetworkPolicy(np.array(_TIPPED_AT_62)), StairBatch.from_stairs([steep]), noise_seeds=np.array([7003]))
    assert not res.tipped[0] and not res.success[0]  # it stalls on that stair, standing


def test_batch_gives_the_same_results_as_one_by_one():
    rng = np.random.default_rng(5)
    w = rng.uniform(-1, 1, (5, 15))
    stairs = [NAMED_STAIRS["thesis_training"], *random_stairs(2, seed=9), NAMED_STAIRS["thesis_zmp"], NAMED_STAIRS["curb_020"]]
    seeds = np.arange(5) + 100
    cfg = SimConfig(budget_factor=1.0)
    batch = simulate(NetworkPolicy(w), StairBatch.from_stairs(stairs), cfg=cfg, noise_seeds=seeds)
    for i in range(5):
        one = simulate(NetworkPolicy(w[i:i + 1]), StairBatch.from_stairs([stairs[i]]), cfg=cfg, noise_seeds=seeds[i:i + 1])
        for k, v in one.row(0).items():
            assert batch.row(i)[k] == v, (i, k)


def test_same_seed_same_run_other_seed_other_noise():
    st = StairBatch.from_stairs([NAMED_STAIRS["thesis_zmp"]])
    a = simulate(hand_policy, st, noise_seeds=1, record=True)
    b = simulate(hand_policy, st, noise_seeds=1, record=True)
    c = simulate(hand_policy, st, noise_seeds=2, record=True)
    assert np.array_equal(a.trace["beta"], b.trace["beta"])
    n = min(len(a.trace["distance"]), len(c.trace["distance"]))
    assert not np.array_equal(a.trace["distance"][:n], c.trace["distance"][:n])


def test_lower_envelope_of_a_flat_robot_is_the_belt_line():
    m = PlanarRobot.from_robot()
    xs, zs = axles(m, np.array(0.0), np.array(0.06), np.array(0.0), np.array(0.0), np.array(0.1))
    g, slope = lower_envelope(xs, zs, m.r, np.array([-0.07, -0.03, 0.0, 0.2, 0.5, 0.65]))
    assert np.isinf(g[0])
    assert g[1] == pytest.approx(0.06 - np.sqrt(0.06**2 - 0.03**2))
    assert np.allclose(g[2:], 0.0, atol=1e-12) and np.allclose(slope[2:], 0.0, atol=1e-9)


def test_thesis_grid_uses_the_physical_reading_and_random_stairs_stay_in_bounds():
    grid = thesis_grid()
    assert len(grid) == 16
    assert {s.steps[0].run for s in grid} == {0.15, 0.20, 0.25, 0.30}
    assert {s.steps[0].rise for s in grid} == {0.10, 0.15, 0.20, 0.25}
    rs = random_stairs(50, seed=4)
    assert rs == random_stairs(50, seed=4) and rs != random_stairs(50, seed=5)
    for s in rs:
        assert 5 <= len(s.steps) <= 12
        assert all(0.10 <= st.rise <= 0.22 and 0.22 <= st.run <= 0.32 for st in s.steps)
        assert len({st.rise for st in s.steps}) > 1  # per-step jitter


def test_hug_depth_of_the_slack_belly():
    from b2p2_core.climbing.model import hug_depth

    m = PlanarRobot.from_robot()
    s = np.array([0.0, 0.02, 0.05, 0.10, m.l1 / 2, m.l1 - 0.05, m.l1])
    d = hug_depth(m, s, 0.01)
    # mid-span: the ellipse of 1 cm slack (foci 0.32 m apart) is 4.03 cm deep, capped at 4 cm
    assert d[4] == pytest.approx(0.04)
    assert d[0] == 0.0 and d[-1] == 0.0  # at the pulleys the belt wraps them
    assert d[1] < d[2] < d[3] <= d[4] and d[2] == pytest.approx(d[5])  # tapers, symmetric
    assert np.all(hug_depth(m, s, 0.0) == 0.0)  # a taut belt does not give
    small = hug_depth(m, np.array([m.l1 / 2]), 0.002)[0]  # 2 mm of slack: sqrt(2 s s1 s2 / L1)
    assert small == pytest.approx(np.sqrt(2 * 0.002 * (m.l1 / 2) ** 2 / m.l1), rel=0.02)


def test_pitch_rate_is_the_mean_rate_over_its_window_and_not_the_settling_bound():
    """beta_rate_max is max |beta(t) - beta(t - window)| / window over the run (beta(t < 0) = 0),
    which, unlike the per-step rate (bounded by the settling search at 128 deg/s), tells the
    controllers apart on the grid and the training stairs."""
    from b2p2_core.climbing.artifact import default_weights_path, load_weights

    cfg = SimConfig()
    dt = cfg.drive_step / cfg.speed
    win = int(round(cfg.rate_window / dt))
    step_bound = 2 * max(cfg.settle_angles) / dt
    stairs = thesis_grid() + [NAMED_STAIRS["thesis_training"], NAMED_STAIRS["curb_025"]]
    w, spec, _ = load_weights(default_weights_path())
    rates = {}
    for name, pol in (("hand", hand_policy), ("net", NetworkPolicy(np.tile(w, (len(stairs), 1)), spec))):
        res = simulate(pol, StairBatch.from_stairs(stairs), cfg=cfg, noise_seeds=3, record=True)
        beta = np.vstack([np.zeros((win, len(stairs))), res.trace["beta"]])
        steps = np.round(res.time / dt).astype(int)
        for i in range(len(stairs)):
            b = beta[:win + steps[i], i]
            want = np.abs(b[win:] - b[:-win]).max() / (win * dt)
            assert res.beta_rate_max[i] == pytest.approx(want, rel=1e-12, abs=1e-12)
        assert res.beta_rate_max.max() <= step_bound + 1e-9
        rates[name] = res.beta_rate_max
    net = np.degrees(rates["net"])
    assert (net >= np.degrees(step_bound) - 1).mean() < 0.25  # not saturated
    assert np.percentile(net, 90) - np.percentile(net, 10) > 15.0  # deg/s of spread
    assert np.median(rates["net"]) < np.median(rates["hand"])


def test_a_descending_batch_is_the_stair_mirrored_with_the_top_landing_first():
    s = parse_stair_spec("3x0.20x0.25")
    st = StairBatch.descending_from([s])
    assert st.descending and st.n_steps[0] == 3 and st.first_riser[0] == 0.0
    np.testing.assert_allclose(st.a[0], [-1e9, 0.0, 0.25, 0.50])
    np.testing.assert_allclose(st.b[0], [0.0, 0.25, 0.50, 1e9])
    np.testing.assert_allclose(st.h[0], [0.60, 0.40, 0.20, 0.0])
    assert st.last_nosing[0] == pytest.approx(0.50)  # the bottom edge, over the ground
    assert st.repeat(2).descending and st.tile(2).size == 2 and st.tile(2).descending


def test_the_hand_descent_posture_goes_down_and_a_raised_front_part_tips_forward():
    from b2p2_core.climbing.network import descent_hand_policy

    stairs = StairBatch.descending_from([NAMED_STAIRS["thesis_real"], parse_stair_spec("6x0.20x0.25")])
    res = simulate(descent_hand_policy, stairs, noise_seeds=3, record=True)
    assert res.success.all() and not res.tipped.any() and res.steps_climbed.tolist() == [10, 6]
    beta = res.trace["beta"]
    # propped on the lowered front part on the landing (15 deg nose-up, model.flat_inclination),
    # then nose-down over the nosings
    assert np.nanmax(beta) == pytest.approx(np.radians(15.4), abs=np.radians(1.0))
    assert np.nanmin(beta) < -np.radians(20.0)
    # the front part raised: past the top edge nothing catches the nose, the CoG passes the
    # frontmost contact and the robot falls forward down the stair
    raised = simulate(lambda d, b, th: np.full_like(d, np.radians(60.0)), stairs, noise_seeds=None)
    assert raised.tipped.all() and (raised.steps_climbed == 0).all()

