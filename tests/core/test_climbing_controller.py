"""The climber's runtime logic (ClimberCore, the stair_climber node's core): the stall detector,
the mass-transfer count, and the top (DONE) declared only on the climber's own evidence.

Going down, the bottom is declared on the same kind of evidence, read on the path's slope.

The false tops are the ones seen in full-system runs on the default stair (10 x 0.20 x 0.25):
the robot pitched up and fell back at the first riser several times, then lay level at the
bottom, and the climber said DONE. Each is driven here through ClimberCore at the node's 20 Hz.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from b2p2_core.climbing.artifact import default_weights_path, load_weights
from b2p2_core.climbing.controller import DONE, FAULT, INTERMEDIATE, LAST_STEP, ClimberConfig, ClimberCore

DT = 0.05  # s, the node's 20 Hz
SPEED = 0.20  # m/s of belt travel while the tracks drive
STAIR_ANGLE = math.atan2(0.20, 0.25)  # rad, 38.7 deg: the default stair's slope
FLIGHT = math.hypot(0.20, 0.25)  # m of travel along the slope per step


class Rig:
    """A ClimberCore fed synthetic sensors at 20 Hz: chassis inclination beta (theta = 0, so
    gamma = beta), ir/distance and the track odometry, which advances by ``rate`` m/s."""

    def __init__(self, descend: bool = False, theta: float = 0.0, **cfg: float) -> None:
        w, spec, _ = load_weights(default_weights_path())
        self.core = ClimberCore(w, spec, ClimberConfig(**cfg))
        self.t = 0.0
        self.s = 0.0  # m, belt travel
        self.theta = theta  # rad, the measured front-part angle
        self.outputs = []
        self._feed(0.0, 0.6)
        ok, why = self.core.request(True, "test", 0.0, descend=descend)
        assert ok, why

    def _feed(self, beta: float, distance: float) -> None:
        c, t = self.core, self.t
        c.on_distance(distance, t)
        c.on_front(beta + self.theta, t)
        c.on_chassis(beta, t)
        c.on_joints(self.theta, 0.095, t)
        c.on_tracks(self.s, self.s, t)

    def run(self, duration: float, beta: Callable[[float], float], distance: Callable[[float], float],
            rate: float = SPEED):
        """``duration`` s with beta(u) and distance(u), u the time (s) since this segment began.
        Returns the first disengaged output, or None while the climber stays engaged."""
        t0 = self.t
        while self.t < t0 + duration - 1e-9:
            self.t += DT
            self.s += rate * DT
            self._feed(beta(self.t - t0), distance(self.t - t0))
            out = self.core.step(self.t)
            self.outputs.append(out)
            if not out.engaged:
                return out
        return None

    def states(self) -> set[int]:
        return {o.state for o in self.outputs}


def _ramp(a: float, b: float, duration: float) -> Callable[[float], float]:
    return lambda u: a + (b - a) * min(u / duration, 1.0)


def _const(v: float) -> Callable[[float], float]:
    return lambda u: v


def _pitch_up_and_fall_back(rig: Rig, cycles: int, ahead_while_pitched: float = 0.30,
                            rate: float = SPEED) -> None:
    """At the first riser: drive level up to it, hook and pitch up to 40 deg (the range finders
    see the next riser ``ahead_while_pitched`` m ahead), fall back to level. The tracks drive
    at ``rate`` m/s the whole time. The climber must not disengage meanwhile."""
    for _ in range(cycles):
        assert rig.run(1.0, _const(0.0), _ramp(0.25, 0.05, 1.0), rate) is None
        assert rig.run(2.0, _ramp(0.0, math.radians(40.0), 2.0), _const(ahead_while_pitched), rate) is None
        assert rig.run(0.4, _ramp(math.radians(40.0), 0.0, 0.4), _const(0.05), rate) is None


def _lie_level(rig: Rig, distance: float, rate: float = SPEED):
    """Level after the fall-backs for up to 30 s: the climber must fail safe (FAULT, tracks
    stopped) top_timeout (10 s) after the chassis went level, never say DONE."""
    t_level = rig.t
    out = rig.run(30.0, _const(0.0), _const(distance), rate)
    assert DONE not in rig.states(), rig.outputs[-1]
    assert out is not None and out.state == FAULT and out.reason.startswith("top not confirmed"), out
    assert out.stop and out.speed == 0.0 and not out.publish_command
    assert 10.0 - 0.2 <= rig.t - t_level <= 10.0 + 2 * DT  # level since the end of the last fall-back
    return out


# -- the false tops ----------------------------------------------------------------------

def test_level_at_the_bottom_with_the_riser_too_close_is_not_the_top():
    """(i) After 4 pitch-ups at the first riser the robot lies level at its foot, nose against the
    riser: the driver says -inf (too close), the tracks spin. -inf is an obstacle at the nose.
    (The stall detector, which stops a robot pushing a riser after stall_time, is off here: this
    is the top's confirmation failing, tested alone.)"""
    rig = Rig(stall_time=0.0)
    _pitch_up_and_fall_back(rig, 4)
    fell_back = len(rig.outputs) - 1
    out = _lie_level(rig, -math.inf)
    assert rig.outputs[-2].distance_input < rig.core.config.ir_max  # the network sees the riser
    # the pitch-ups with the tracks driving fool the height estimate and the transfer count alone
    assert rig.outputs[fell_back].height >= rig.core.config.min_climb_height
    assert rig.outputs[fell_back].steps_climbed == 4
    assert "obstacle ahead (too close: -inf)" in out.reason


def test_level_at_the_bottom_with_nothing_in_range_is_not_the_top():
    """(ii) The same, then the robot lies back from the stair: nothing in range (+inf), the
    tracks drive. The last step was never seen from the stair: the range finders saw the next
    riser at every pitch-up."""
    rig = Rig()
    _pitch_up_and_fall_back(rig, 4)
    out = _lie_level(rig, math.inf)
    assert "the last step was not seen from the stair" in out.reason


def test_pitching_without_net_progress_is_not_a_climb():
    """(iii-a) Pitch-ups and fall-backs with the odometry standing still (no net progress), even
    with nothing in range at every pitch-up, then level with nothing ahead."""
    rig = Rig()
    _pitch_up_and_fall_back(rig, 4, ahead_while_pitched=math.inf, rate=0.0)
    out = _lie_level(rig, math.inf, rate=0.0)
    assert "height estimate 0.00 m < min_climb_height" in out.reason


def test_a_robot_that_slid_back_is_not_at_the_top():
    """(iii-b) Pitch-ups with nothing in range, then the robot slides back down with the tracks
    back-driven (odometry going backwards while pitched: the height estimate returns to ~0) and
    lies level with nothing in range while the odometry keeps going back."""
    rig = Rig()
    _pitch_up_and_fall_back(rig, 3, ahead_while_pitched=math.inf)
    assert rig.run(2.0, _ramp(0.0, math.radians(40.0), 2.0), _const(math.inf)) is None
    pitched = len(rig.outputs) - 1
    assert rig.run(2.0, _ramp(math.radians(40.0), math.radians(4.0), 2.0), _const(math.inf), rate=-SPEED) is None
    slid = len(rig.outputs) - 1
    out = _lie_level(rig, math.inf, rate=-0.05)
    assert "level with nothing ahead over -" in out.reason  # net travel backwards
    assert rig.outputs[slid].height < rig.outputs[pitched].height - 0.1


# -- the true top -------------------------------------------------------------------------

def _climb_default_stair(rig: Rig, steps: int = 10) -> None:
    """A synthetic climb of ``steps`` x (0.20 x 0.25): the hook at the first riser, then the
    chassis at the stair's 38.7 deg with one mass transfer per step (the pitch rises 8 deg as
    the front reaches over the next nosing and drops back), the range to the next riser running
    down at every step; from the last step on, nothing in range. Ends pitched 8 deg above the
    stair angle on the last step, before its mass transfer (onto the landing)."""
    per = FLIGHT / SPEED  # s per step

    def beta(u: float) -> float:
        k, f = divmod(min(u / per, steps - 1e-9), 1.0)
        bump = 8.0 * f / 0.85 if f < 0.85 or k >= steps - 1 else 8.0 * (1.0 - f) / 0.15
        return STAIR_ANGLE + math.radians(min(bump, 8.0))

    def distance(u: float) -> float:
        k, f = divmod(min(u / per, steps - 1e-9), 1.0)
        return math.inf if k >= steps - 1 else 0.35 - 0.30 * f

    assert rig.run(2.0, _const(0.0), _ramp(0.45, 0.05, 2.0)) is None
    assert rig.run(1.5, _ramp(0.0, STAIR_ANGLE, 1.5), _const(0.30)) is None
    assert rig.run(steps * per, beta, distance) is None
    assert rig.outputs[-1].state == LAST_STEP


def test_a_climb_of_the_default_stair_ends_done_at_the_top():
    rig = Rig()
    _climb_default_stair(rig)
    # the last mass transfer onto the landing, then level with nothing ahead
    assert rig.run(0.5, _ramp(STAIR_ANGLE + math.radians(8.0), 0.0, 0.5), _const(math.inf)) is None
    s_level = rig.s
    out = rig.run(10.0, _const(0.0), _const(math.inf))
    assert out is not None and out.state == DONE, rig.outputs[-1]
    assert out.stop and out.speed == 0.0 and not out.publish_command
    assert out.reason.startswith("done: at the top")
    cfg = rig.core.config
    assert cfg.done_distance - 1e-9 <= out.top_travel <= cfg.done_distance + SPEED * DT + 1e-9
    assert cfg.done_distance - 1e-9 <= rig.s - s_level <= cfg.done_distance + 2 * SPEED * DT
    assert 1.95 <= out.height <= 2.4  # 10 x 0.20 m, and a little more from the hook and the transfers
    assert out.steps_climbed == 10
    assert FAULT not in rig.states()


def test_level_on_the_landing_but_a_riser_ahead_keeps_climbing():
    """A level landing with the next riser in range is not the top: no DONE, and no fault
    while the robot drives towards it (within top_timeout)."""
    rig = Rig()
    _climb_default_stair(rig, steps=3)
    assert rig.run(0.5, _ramp(STAIR_ANGLE + math.radians(8.0), 0.0, 0.5), _const(0.7)) is None
    assert rig.run(3.0, _const(0.0), _ramp(0.7, 0.1, 3.0)) is None
    assert rig.outputs[-1].state == INTERMEDIATE and DONE not in rig.states()


def test_one_drop_of_the_pitch_is_one_mass_transfer():
    rig = Rig()
    assert rig.run(1.0, _ramp(0.0, math.radians(45.0), 1.0), _const(0.3)) is None
    assert rig.run(0.5, _ramp(math.radians(45.0), 0.0, 0.5), _const(0.3)) is None
    assert rig.core.steps == 1  # a 45 deg drop, not seven 6 deg ones


# -- the stall detector -------------------------------------------------------------------

def test_a_jammed_robot_disengages_after_stall_time():
    rig = Rig()
    out = rig.run(30.0, lambda u: math.radians(53.4 + 0.3 * math.sin(7 * u)), _const(0.4))
    assert out is not None and out.state == FAULT and "stalled" in out.reason, out
    assert out.stop and out.speed == 0.0
    assert 6.0 <= rig.t <= 6.2
    assert rig.core.counters["stalls"] == 1


def test_climbing_pitch_swings_and_level_driving_never_stall():
    # a climb: the pitch swings by 12 deg every 2.5 s (one mass transfer per step)
    rig = Rig()
    assert rig.run(60.0, lambda u: math.radians(30.0 + 6.0 * math.sin(2 * math.pi * u / 2.5)), _const(0.4)) is None
    # a stair whose nosings the chassis spans: the pitch stays at the stair angle, the range
    # to the next riser runs down and jumps back at every step (0.25 m run at ~0.17 m/s)
    rig = Rig()
    assert rig.run(60.0, _const(math.radians(33.7)), lambda u: 0.45 - 0.17 * (u % 1.5)) is None
    # level on a long landing or the approach: no stall detection below hook_inclination
    rig = Rig()
    assert rig.run(60.0, _const(math.radians(1.0)), _const(0.4)) is None
    assert rig.core.counters["stalls"] == 0


def _steep_climb(ahead: Callable[[float], float], duration: float = 30.0):
    """A 45 deg stair the chassis spans: ir/distance (from the nose) reads -inf all along,
    the front sensors (from the IR support) read ``ahead(t)``. First disengaged output or None."""
    rig = Rig()
    beta = math.radians(45.0)
    t0 = rig.t
    while rig.t < t0 + duration:
        rig.t += DT
        rig.s += SPEED * DT
        rig._feed(beta, -math.inf)
        rig.core.on_front_ranges([math.inf, ahead(rig.t - t0), ahead(rig.t - t0) + 0.01, math.nan], rig.t)
        out = rig.core.step(rig.t)
        if not out.engaged:
            return out
    return None


def test_the_stall_detector_watches_the_support_range_not_the_nose_distance():
    # moving: the support's range saws by one run (0.15 m) per step, although the nose
    # distance never changes (-inf)
    assert _steep_climb(lambda u: 0.33 - 0.14 * ((u % 1.06) / 1.06)) is None
    # jammed: nothing the range finders see changes
    out = _steep_climb(lambda u: 0.30)
    assert out is not None and "stalled" in out.reason, out


def test_a_robot_pushing_a_riser_level_is_stopped_as_stalled():
    # level against a riser it cannot hook (the nose at it: -inf, the support's range still):
    # stopped after stall_time instead of pushing for ever
    rig = Rig()
    out = rig.run(30.0, _const(math.radians(0.5)), _const(-math.inf))
    assert out is not None and out.state == FAULT and "stalled" in out.reason, out
    assert 6.0 <= rig.t <= 6.2
    # level and approaching a riser (the range shrinks), or level with the riser 0.3 m ahead:
    # no stall
    rig = Rig()
    assert rig.run(3.0, _const(0.0), lambda u: 0.5 - 0.15 * u) is None
    rig = Rig()
    assert rig.run(30.0, _const(0.0), _const(0.3)) is None


def test_stall_time_zero_disables_the_detector():
    rig = Rig(stall_time=0.0)
    assert rig.run(30.0, _const(math.radians(40.0)), _const(0.4)) is None


# -- descent -----------------------------------------------------------------------------

def _descend_default_stair(rig: Rig, steps: int, prop: float) -> None:
    """Facing down the default stair with the front part lowered (``prop``: the inclination
    that posture gives on flat ground): the top landing, then per step the chassis tips
    nose-down along the flight and recovers by 8 deg as the front part takes the next tread."""
    assert rig.run(1.0, _const(prop), _const(math.inf)) is None
    assert rig.run(1.0, _ramp(prop, -STAIR_ANGLE, 1.0), _const(math.inf)) is None
    for _ in range(steps):
        assert rig.run(FLIGHT / SPEED - 0.5, _const(-STAIR_ANGLE), _const(math.inf)) is None
        assert rig.run(0.5, _ramp(-STAIR_ANGLE + math.radians(8.0), -STAIR_ANGLE, 0.5), _const(math.inf)) is None


def test_a_descent_ends_done_at_the_bottom_with_the_front_part_lowered():
    """The lowered front part props the chassis 15 deg nose-up on flat ground: that is level
    for the descent (model.flat_inclination), at the top landing as at the bottom."""
    from b2p2_core.climbing.model import PlanarRobot, flat_inclination

    theta = math.radians(-30.0)
    prop = float(flat_inclination(PlanarRobot.from_robot(), theta, 0.095))
    assert math.radians(14.0) < prop < math.radians(17.0)
    rig = Rig(descend=True, theta=theta)
    assert rig.run(2.0, _const(prop), _const(math.inf)) is None
    assert rig.outputs[-1].theta == math.radians(-30.0)  # the hand descent posture
    assert rig.outputs[-1].speed == rig.core.config.descent_speed
    assert DONE not in rig.states() and FAULT not in rig.states()  # level on the top landing: not the bottom
    _descend_default_stair(rig, 6, prop)
    assert rig.run(0.5, _ramp(-STAIR_ANGLE, prop, 0.5), _const(math.inf)) is None
    s_level = rig.s
    out = rig.run(12.0, _const(prop), _const(math.inf))
    assert out is not None and out.state == DONE, rig.outputs[-1]
    assert out.reason.startswith("done: at the bottom") and out.stop and out.speed == 0.0
    cfg = rig.core.config
    assert cfg.descent_done_distance - 1e-9 <= rig.s - s_level <= cfg.descent_done_distance + 2 * SPEED * DT
    assert -1.9 <= out.height <= -1.2  # 6 x 0.20 m down, and the tip-in and the last ramp


def test_a_descent_that_stays_on_its_first_tread_is_not_the_bottom():
    """Nose-down once, then level: no height lost, no transfer; after top_timeout a FAULT."""
    rig = Rig(descend=True)
    assert rig.run(1.0, _ramp(0.0, math.radians(-20.0), 1.0), _const(math.inf)) is None
    assert rig.run(0.3, _ramp(math.radians(-20.0), 0.0, 0.3), _const(math.inf)) is None
    out = rig.run(20.0, _const(0.0), _const(math.inf), rate=0.0)
    assert out is not None and out.state == FAULT and out.reason.startswith("bottom not confirmed"), out
    assert "height estimate" in out.reason and DONE not in rig.states()


def test_a_descent_whose_bottom_could_never_be_confirmed_is_refused():
    w, spec, _ = load_weights(default_weights_path())
    core = ClimberCore(w, spec, ClimberConfig(top_timeout=4.0))  # 1.0 m at 0.15 m/s takes 6.7 s
    core.on_distance(0.6, 0.0); core.on_front(0.0, 0.0); core.on_chassis(0.0, 0.0)
    core.on_joints(0.0, 0.095, 0.0); core.on_tracks(0.0, 0.0, 0.0)
    ok, why = core.request(True, "test", 0.0, descend=True)
    assert not ok and "refused to descend" in why and "6.7 s" in why, why
    assert core.request(True, "test", 0.0)[0]  # climbing is still allowed



def test_going_down_nose_down_beyond_the_margin_disengages():
    rig = Rig(descend=True)
    assert rig.run(1.0, _ramp(0.0, math.radians(-40.0), 1.0), _const(math.inf)) is None
    out = rig.run(2.0, _ramp(math.radians(-40.0), math.radians(-70.0), 1.0), _const(math.inf))
    assert out is not None and out.state == FAULT and "tip-over margin" in out.reason, out
    assert out.stop and out.speed == 0.0 and not out.publish_command
    assert math.radians(-66.0) <= rig.outputs[-2].inclination_input <= math.radians(-64.0)


def test_a_descent_that_never_finds_the_top_edge_stops():
    """Level on and on (no edge ahead: a long landing, a wrong way): a FAULT after
    descent_edge_distance of odometry, the tracks stopped."""
    rig = Rig(descend=True)
    out = rig.run(60.0, _const(0.0), _const(math.inf))
    assert out is not None and out.state == FAULT and out.reason.startswith("no top edge"), out
    assert out.stop and out.speed == 0.0
    assert rig.core.config.descent_edge_distance <= out.odometry <= rig.core.config.descent_edge_distance + 0.02


def test_a_descent_jammed_nose_down_is_stopped_as_stalled():
    """Nose-down on the flight and the pitch no longer moving (the front part against a riser,
    the tracks slipping): the stall detector, on the path's slope, stops it after stall_time."""
    rig = Rig(descend=True, stall_time=6.0)
    assert rig.run(1.0, _ramp(0.0, math.radians(-35.0), 1.0), _const(math.inf)) is None
    t0 = rig.t
    out = rig.run(20.0, _const(math.radians(-35.0)), _const(math.inf))
    assert out is not None and out.state == FAULT and out.reason.startswith("stalled: slope -35.0 deg"), out
    assert 6.0 - DT <= rig.t - t0 <= 6.0 + 3 * DT


def test_a_regular_descent_with_the_front_part_lowered_does_not_stall():
    """Level on the top landing with the front part lowered (15 deg nose up: that is level
    going down) for longer than stall_time: no stall."""
    from b2p2_core.climbing.model import PlanarRobot, flat_inclination

    theta = math.radians(-30.0)
    prop = float(flat_inclination(PlanarRobot.from_robot(), theta, 0.095))
    rig = Rig(descend=True, theta=theta, stall_time=6.0)
    assert rig.run(12.0, _const(prop), _const(math.inf)) is None
