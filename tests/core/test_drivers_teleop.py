"""Teleop logic: mappings and every safety case (no ROS)."""

from __future__ import annotations

import math

import pytest

from b2p2_core.teleop import (
    COMMAND_POSITION,
    COMMAND_RATE,
    MODE_KEEP,
    MODE_RELAXED,
    MODE_TENSIONED,
    ZERO_FRONT,
    ZERO_TWIST,
    TeleopConfig,
    TeleopLogic,
)

CFG = dict(enable_button=4, enable_turbo_button=5, axis_linear_x=1, scale_linear_x=0.5, scale_linear_turbo_x=1.5,
           axis_angular_yaw=0, scale_angular_yaw=1.0, scale_angular_turbo_yaw=2.5, axis_front=4, scale_front=0.8,
           axis_elongation=3, scale_elongation=0.04, mode_toggle_button=3, engage_button=7, disengage_button=2,
           estop_button=1, estop_release_button=0, joy_timeout=0.5)


def joy(lx=0.0, ly=0.0, rx=0.0, ry=0.0, pressed=()):
    return [lx, ly, 1.0, rx, ry, 1.0, 0.0, 0.0], [1 if i in pressed else 0 for i in range(11)]


def logic(**over):
    return TeleopLogic(TeleopConfig.from_dict({**CFG, **over}))


def test_enable_scales_turbo_and_one_zero_on_release():
    t = logic()
    out = t.on_joy(*joy(ly=1.0, lx=-0.5), now=0.0)
    assert out.twist is None and out.front is None          # not enabled: nothing at all
    out = t.on_joy(*joy(ly=1.0, lx=-0.5, pressed=(4,)), now=0.05)
    assert out.twist.linear_x == pytest.approx(0.5) and out.twist.angular_z == pytest.approx(-0.5)
    out = t.on_joy(*joy(ly=-1.0, pressed=(5,)), now=0.1)   # turbo alone enables, turbo scales
    assert out.twist.linear_x == pytest.approx(-1.5)
    out = t.on_joy(*joy(ly=1.0), now=0.15)                 # release: exactly one zero command
    assert out.twist == ZERO_TWIST and out.front == ZERO_FRONT and out.stop_reason == "enable released"
    for k in range(10):                                    # and then nothing, never a repetition
        out = t.on_joy(*joy(ly=1.0), now=0.2 + 0.05 * k)
        assert out.twist is None and out.front is None
        assert t.on_tick(0.2 + 0.05 * k).twist is None
    assert t.stops == 1


def test_joy_silence_timeout_one_zero_then_nothing():
    t = logic()
    t.on_joy(*joy(ly=0.8, pressed=(4,)), now=1.0)
    assert t.on_tick(1.4).twist is None                    # within the timeout
    out = t.on_tick(1.51)
    assert out.twist == ZERO_TWIST and "no Joy" in out.stop_reason
    assert t.on_tick(2.0).twist is None and t.on_tick(5.0).twist is None
    out = t.on_joy(*joy(ly=0.8, pressed=(4,)), now=6.0)    # still held since before: not re-armed
    assert out.twist is None
    t.on_joy(*joy(ly=0.8), now=6.05)                       # released ...
    out = t.on_joy(*joy(ly=0.8, pressed=(4,)), now=6.1)    # ... and pressed again: a fresh command
    assert out.twist.linear_x == pytest.approx(0.4)


def test_joystick_loss_one_zero_and_disengage():
    t = logic()
    t.on_joy(*joy(ly=0.8, pressed=(4,)), now=0.0)
    out = t.on_joy_lost(0.1)
    assert out.twist == ZERO_TWIST and out.stop_reason == "joystick lost"
    assert t.on_joy_lost(0.2).twist is None                # idempotent
    # a Joy still in flight when the loss was reported (enable held) must not restart
    assert t.on_joy(*joy(ly=0.8, pressed=(4,)), now=0.21).twist is None
    t.on_joy(*joy(), now=0.3)                              # replugged pad: init state, released
    assert t.on_joy(*joy(ly=0.8, pressed=(4,)), now=0.35).twist.linear_x == pytest.approx(0.4)
    t2 = logic(estop_on_joy_loss=True)
    t2.set_climber_engaged(True)
    out = t2.on_joy_lost(0.0)
    assert out.engage is False and out.estop is True


def test_inverted_reverse_and_clamps():
    t = logic(inverted_reverse=True, scale_linear_x=5.0)
    out = t.on_joy(*joy(ly=-1.0, lx=0.5, pressed=(4,)), now=0.0)
    assert out.twist.angular_z == pytest.approx(-0.5) and out.twist.linear_x == pytest.approx(-1.5)  # max 1.5 m/s


def test_front_rate_and_elongation_only_relaxed():
    t = logic()
    out = t.on_joy(*joy(ry=0.5, rx=1.0, pressed=(4,)), now=0.0)
    f = out.front
    assert f.command_type == COMMAND_RATE and f.theta_rate == pytest.approx(0.4) and f.elongation_rate == 0.0
    assert f.mode == MODE_KEEP and math.isnan(f.theta)
    out = t.on_joy(*joy(pressed=(4, 3)), now=0.05)          # Y: toggle tensioned -> relaxed
    assert out.front.mode == MODE_RELAXED
    out = t.on_joy(*joy(rx=1.0, pressed=(4,)), now=0.1)
    assert out.front.elongation_rate == pytest.approx(0.04) and out.front.mode == MODE_RELAXED
    out = t.on_joy(*joy(pressed=(4, 3)), now=0.15)
    assert out.front.mode == MODE_TENSIONED


def test_front_position_mode_and_elongation_integration():
    t = logic(front_command="position", scale_front=1.0, front_offset=0.1)
    t.set_measured(MODE_RELAXED, 0.1)
    out = t.on_joy(*joy(ry=0.5, pressed=(4,)), now=0.0)
    assert out.front.command_type == COMMAND_POSITION and out.front.theta == pytest.approx(0.6)
    assert out.front.elongation == pytest.approx(0.1)
    out = t.on_joy(*joy(rx=1.0, pressed=(4,)), now=0.1)
    assert out.front.elongation == pytest.approx(0.104)
    for k in range(100):
        out = t.on_joy(*joy(rx=1.0, pressed=(4,)), now=0.2 + 0.1 * k)
    assert out.front.elongation == pytest.approx(0.20)      # clamped to the travel


def test_estop_set_and_release_needs_enable():
    t = logic()
    out = t.on_joy(*joy(ly=1.0, pressed=(4,)), now=0.0)
    out = t.on_joy(*joy(ly=1.0, pressed=(4, 1)), now=0.05)
    assert out.estop is True and out.twist == ZERO_TWIST    # e-stop press also stops
    out = t.on_joy(*joy(pressed=(0,)), now=0.1)
    assert out.estop is None and "ignored" in out.events[-1]
    t.on_joy(*joy(), now=0.15)
    out = t.on_joy(*joy(pressed=(4, 0)), now=0.2)
    assert out.estop is False


def test_engage_disengage_and_climber_takes_over():
    t = logic()
    out = t.on_joy(*joy(pressed=(4, 7)), now=0.0)
    assert out.engage is True
    t.set_climber_engaged(True)
    out = t.on_joy(*joy(ly=1.0, pressed=(4,)), now=0.05)
    assert out.twist == ZERO_TWIST and out.stop_reason == "stair climber engaged"  # hand-over: one zero
    out = t.on_joy(*joy(ly=1.0, pressed=(4,)), now=0.07)
    assert out.twist is None                                # then the climber drives alone
    out = t.on_joy(*joy(pressed=(4, 2)), now=0.1)
    assert out.engage is False
    out = t.on_joy(*joy(), now=0.15)                         # deadman released while climbing
    assert out.engage is False


def test_the_descend_button_engages_the_climber_to_descend():
    t = logic(descend_button=8)
    out = t.on_joy(*joy(pressed=(4, 8)), now=0.0)
    assert out.engage is True and out.descend is True
    out = t.on_joy(*joy(pressed=(4, 8)), now=0.05)
    assert out.engage is None  # still held: an edge, not a level
    t.on_joy(*joy(pressed=(4,)), now=0.1)
    out = t.on_joy(*joy(pressed=(4, 7)), now=0.15)
    assert out.engage is True and out.descend is False  # the engage button climbs


def test_malformed_joy_is_harmless():
    t = logic()
    out = t.on_joy([math.nan, math.inf], [0, 0, 0, 0, 1], now=0.0)
    assert out.twist == ZERO_TWIST.__class__(0.0, 0.0) and t.malformed >= 1
    out = t.on_joy([], [], now=0.1)
    assert out.twist == ZERO_TWIST                          # one zero on the (implicit) release
    with pytest.raises(ValueError):
        TeleopConfig.from_dict({"front_command": "jerk"})
    with pytest.raises(ValueError):
        TeleopConfig.from_dict({"bogus": 1})
    assert TeleopConfig.from_dict({"axis_linear.x": 3}).axis_linear_x == 3


def test_a_posture_button_held_with_enable_asks_the_posture_and_leaves_the_front_part_to_it():
    t = logic(postures=["flat", "stowed"], posture_buttons=[9, 10])
    out = t.on_joy(*joy(pressed=(9,)), now=0.0)                   # no enable: nothing
    assert out.posture == "" and t.posture == ""
    t.on_joy(*joy(pressed=(4,)), now=0.05)
    out = t.on_joy(*joy(ly=0.5, pressed=(4, 10)), now=0.1)       # enable held: the posture, in relaxed mode
    assert out.posture == "stowed" and t.posture == "stowed" and t.mode == MODE_RELAXED
    assert out.front is None and out.twist.linear_x == pytest.approx(0.25)  # the tracks still follow the stick
    out = t.on_joy(*joy(pressed=(4, 10)), now=0.15)               # held, no new edge: the posture goes on
    assert out.posture == "" and out.posture_cancel == "" and out.front is None
    t.posture_ended()                                             # reached: the axes drive the front part again
    out = t.on_joy(*joy(pressed=(4,)), now=0.2)
    assert out.front is not None and out.front.mode == MODE_RELAXED and out.front.theta_rate == 0.0


def test_a_posture_stops_on_release_on_a_front_axis_and_on_joystick_loss():
    t = logic(postures=["flat"], posture_buttons=[9])
    t.on_joy(*joy(pressed=(4,)), now=0.0)
    assert t.on_joy(*joy(pressed=(4, 9)), now=0.05).posture == "flat"
    out = t.on_joy(*joy(), now=0.1)                               # enable released
    assert out.posture_cancel == "enable released" and t.posture == ""
    t.on_joy(*joy(pressed=(4,)), now=0.15)
    assert t.on_joy(*joy(pressed=(4, 9)), now=0.2).posture == "flat"
    out = t.on_joy(*joy(ry=0.6, pressed=(4, 9)), now=0.25)       # the operator takes the front part back
    assert out.posture_cancel == "the front-part axes moved" and out.front.theta_rate == pytest.approx(0.48)
    t.on_joy(*joy(pressed=(4,)), now=0.3)
    assert t.on_joy(*joy(pressed=(4, 9)), now=0.35).posture == "flat"
    assert t.on_joy_lost(0.4).posture_cancel == "joystick lost"
    with pytest.raises(ValueError, match="same length"):
        logic(postures=["flat", "stowed"], posture_buttons=[9])
