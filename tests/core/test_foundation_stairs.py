"""The shared stair format."""

from __future__ import annotations

import math

import pytest

from b2p2_core.stairs import NAMED_STAIRS, Stair, Step, parse_stair_spec, stair_from_mapping


def test_thesis_stairs():
    real = NAMED_STAIRS["thesis_real"]
    assert len(real.steps) == 10 and {(s.rise, s.run) for s in real.steps} == {(0.20, 0.25)}
    assert real.height == pytest.approx(2.0)
    training = NAMED_STAIRS["thesis_training"]
    assert [(s.rise, s.run) for s in training.steps[::3]] == [(0.10, 0.30), (0.20, 0.30), (0.15, 0.25)]


def test_yaml_and_shorthand_agree():
    a = parse_stair_spec("3x0.10x0.30+2x0.20x0.25")
    b = stair_from_mapping({"repeat": [{"count": 3, "rise": 0.1, "run": 0.3},
                                       {"count": 2, "rise": 0.2, "run": 0.25}]})
    assert a.steps == b.steps
    assert stair_from_mapping(__import__("yaml").safe_load(a.to_yaml())).steps == a.steps


def test_profile_geometry():
    s = Stair(steps=(Step(0.1, 0.3), Step(0.2, 0.25, landing=0.5)), approach=1.0, top=1.0)
    assert s.nosings().tolist() == [[1.0, 0.1], [1.3, pytest.approx(0.3)]]
    assert s.height_at([0.99, 1.0, 1.29, 1.3, 2.5]).tolist() == pytest.approx([0, 0.1, 0.1, 0.3, 0.3])
    assert s.length == pytest.approx(1.0 + 0.3 + 0.25 + 0.5 + 1.0)
    assert s.polyline()[-1].tolist() == pytest.approx([s.length, 0.3])


@pytest.mark.parametrize("bad", ["", "3x0.1", "abc", "2x-0.1x0.3"])
def test_bad_specs_raise_clear_errors(bad):
    with pytest.raises(ValueError):
        parse_stair_spec(bad)


def test_bad_steps_rejected():
    with pytest.raises(ValueError):
        Step(float("nan"), 0.3)
    with pytest.raises(ValueError):
        Step(0.1, 0.0)


def test_a_stair_says_where_the_robot_starts():
    from b2p2_core.sim.world import TOP_START, stair_world_mapping, world_from_mapping
    from b2p2_core.stairs import Stair, stair_from_mapping

    st = stair_from_mapping({"name": "down", "start": "top", "repeat": [{"count": 4, "rise": 0.2, "run": 0.25}]})
    assert st.start == "top" and stair_from_mapping(st.to_mapping()) == st
    assert stair_from_mapping({"steps": [{"rise": 0.2, "run": 0.3}]}).start == "bottom"
    with pytest.raises(ValueError, match="start must be one of bottom, top"):
        stair_from_mapping({"start": "middle", "steps": [{"rise": 0.2, "run": 0.3}]})
    top_nosing = st.approach + 3 * 0.25
    # a world of that stair, given no robot_start, puts the robot on the top landing facing down
    w = world_from_mapping({"obstacles": [{"type": "stair", "stair": st.to_mapping(), "x": 2.0}]})
    assert w.robot_start == pytest.approx((2.0 + top_nosing + TOP_START, 0.0, math.pi))
    assert w.height_at(w.robot_start[0]) == pytest.approx(0.8)
    w = world_from_mapping(stair_world_mapping(st, start_y=0.1))
    assert w.robot_start == pytest.approx((top_nosing + TOP_START, 0.1, math.pi))
    # a short top landing: inside it
    short = Stair(steps=st.steps, top=0.3, start="top")
    x, _, _ = world_from_mapping(stair_world_mapping(short)).robot_start
    assert x == pytest.approx(short.length - 0.1)
    # an explicit robot_start wins; a bottom start is x = 0 facing up
    assert world_from_mapping({"robot_start": {"x": 0.5}, "obstacles": [{"type": "stair", "stair": st.to_mapping()}]}
                              ).robot_start == (0.5, 0.0, 0.0)
    assert world_from_mapping(stair_world_mapping(Stair(steps=st.steps))).robot_start == (0.0, 0.0, 0.0)
