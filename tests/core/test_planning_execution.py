"""A planned path executed: the set-point along the waypoints at their times, and the named
postures it goes to."""

from __future__ import annotations

import numpy as np
import pytest

from b2p2_core.planning.execution import TimedPath
from b2p2_core.postures import load_postures, postures_from_mapping
from b2p2_core.robot import load_robot
from b2p2_core.tension import perimeter_scalar, tensioned_elongation_scalar


def test_the_set_point_runs_along_each_segment_at_the_planned_times():
    path = TimedPath.of([0.0, 1.0, 3.0], [[0.0, 0.10], [0.5, 0.12], [0.5, 0.16]])
    assert path.duration == 3.0
    assert np.array_equal(path.at(-1.0), [0.0, 0.10]) and np.array_equal(path.at(0.0), [0.0, 0.10])
    assert np.allclose(path.at(0.5), [0.25, 0.11])
    assert np.allclose(path.at(1.0), [0.5, 0.12])
    assert np.allclose(path.at(2.5), [0.5, 0.15])
    assert np.array_equal(path.at(3.0), [0.5, 0.16]) and np.array_equal(path.at(99.0), [0.5, 0.16])


def test_two_waypoints_at_one_time_jump_to_the_later_one():
    path = TimedPath.of([0.0, 1.0, 1.0, 2.0], [[0.0], [1.0], [2.0], [3.0]])
    assert np.allclose(path.at(1.0), [2.0]) and np.allclose(path.at(1.5), [2.5])


@pytest.mark.parametrize("times, points", [
    ([], []),
    ([0.0, 1.0], [[0.0, 0.1]]),
    ([0.5, 1.0], [[0.0, 0.1], [0.1, 0.1]]),
    ([0.0, 2.0, 1.0], [[0.0], [0.1], [0.2]]),
    ([0.0, float("nan")], [[0.0], [0.1]]),
    ([0.0, 1.0], [[0.0], [float("inf")]]),
])
def test_a_malformed_path_is_refused(times, points):
    with pytest.raises(ValueError):
        TimedPath.of(times, points)


def test_the_shipped_postures_lie_in_the_band_and_tensioned_means_the_nominal_track():
    robot = load_robot()
    postures = load_postures()
    assert {"flat", "stair_approach", "stowed"} <= set(postures)
    for p in postures.values():
        assert robot.track_min_length <= perimeter_scalar(robot, p.theta, p.elongation) <= robot.track_max_length
    flat = postures["flat"]
    assert flat.theta == 0.0 and flat.elongation == pytest.approx(tensioned_elongation_scalar(robot, 0.0))


@pytest.mark.parametrize("spec, what", [
    ({"postures": {"up": {"theta": 2.0}}}, "joint limits"),
    ({"postures": {"slack": {"theta": 0.0, "elongation": 0.0}}}, "outside"),
    ({"postures": {"nothing": {}}}, "needs theta"),
    ({"postures": {"odd": {"theta": "up"}}}, "needs theta"),
    ({}, "no 'postures'"),
])
def test_a_posture_outside_the_robot_is_refused_naming_it(spec, what):
    with pytest.raises(ValueError, match=what):
        postures_from_mapping(spec, load_robot(), "test.yaml")
