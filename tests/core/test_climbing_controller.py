"""The climber's runtime logic (ClimberCore, the stair_climber node's core): the stall detector."""

from __future__ import annotations

import math

from b2p2_core.climbing.artifact import default_weights_path, load_weights
from b2p2_core.climbing.controller import FAULT, ClimberConfig, ClimberCore


def _engaged(**cfg) -> ClimberCore:
    w, spec, _ = load_weights(default_weights_path())
    core = ClimberCore(w, spec, ClimberConfig(**cfg))
    _feed(core, 0.0, 0.0)
    ok, why = core.request(True, "test", 0.0)
    assert ok, why
    return core


def _feed(core: ClimberCore, beta: float, now: float, distance: float = 0.4) -> None:
    core.on_distance(distance, now)
    core.on_front(beta, now)  # theta = 0: beta = gamma
    core.on_chassis(beta, now)
    core.on_joints(0.0, 0.095, now)


def _run(core: ClimberCore, beta_of_t, until: float, dt: float = 0.05, distance_of_t=lambda t: 0.4):
    """Steps the core at 20 Hz; returns the first disengaged output and its time, or (None, until)."""
    t = 0.0
    while t < until:
        t += dt
        _feed(core, beta_of_t(t), t, distance_of_t(t))
        out = core.step(t)
        if not out.engaged:
            return out, t
    return None, until


def test_a_jammed_robot_disengages_after_stall_time():
    core = _engaged()
    out, t = _run(core, lambda t: math.radians(53.4 + 0.3 * math.sin(7 * t)), 30.0)
    assert out is not None and out.state == FAULT and "stalled" in out.reason, out
    assert out.stop and out.speed == 0.0
    assert 6.0 <= t <= 6.2
    assert core.counters["stalls"] == 1


def test_climbing_pitch_swings_and_level_driving_never_stall():
    # a climb: the pitch swings by 12 deg every 2.5 s (one mass transfer per step)
    core = _engaged()
    out, _ = _run(core, lambda t: math.radians(30.0 + 6.0 * math.sin(2 * math.pi * t / 2.5)), 60.0)
    assert out is None
    # a stair whose nosings the chassis spans: the pitch stays at the stair angle, the range
    # to the next riser runs down and jumps back at every step (0.25 m run at ~0.17 m/s)
    core = _engaged()
    out, _ = _run(core, lambda t: math.radians(33.7), 60.0, distance_of_t=lambda t: 0.45 - 0.17 * (t % 1.5))
    assert out is None
    # level on a long landing or the approach: no stall detection below hook_inclination
    core = _engaged()
    out, _ = _run(core, lambda t: math.radians(1.0), 60.0)
    assert out is None
    assert core.counters["stalls"] == 0


def test_stall_time_zero_disables_the_detector():
    core = _engaged(stall_time=0.0)
    out, _ = _run(core, lambda t: math.radians(40.0), 30.0)
    assert out is None
