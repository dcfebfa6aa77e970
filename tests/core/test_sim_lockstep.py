"""The lockstep gate: simulated time may advance only while every active participant keeps up."""

from __future__ import annotations

import pytest

from b2p2_core.sim.lockstep import LockstepGate


def test_a_participant_gates_nothing_before_its_first_report():
    gate = LockstepGate(timeout=5.0)
    gate.add("servo", 0.04)
    assert gate.holder(10.0, wall=0.0) == (None, [])


def test_time_is_held_beyond_the_lag_and_released_by_progress():
    gate = LockstepGate(timeout=5.0)
    gate.add("servo", 0.04)
    gate.report("servo", 1.00, wall=0.0)
    assert gate.holder(1.04, wall=0.0)[0] is None          # exactly the allowed lag
    holder, lost = gate.holder(1.05, wall=0.1)
    assert holder is not None and holder.name == "servo" and not lost
    gate.report("servo", 1.02, wall=0.2)
    assert gate.holder(1.05, wall=0.2)[0] is None
    assert gate.participants["servo"].holds == 1
    assert gate.held_total(wall=0.2) == pytest.approx(0.1)


def test_the_slowest_participant_holds_and_progress_never_goes_back():
    gate = LockstepGate(timeout=5.0)
    gate.add("fast", 0.04)
    gate.add("slow", 0.09)
    gate.report("fast", 2.0, wall=0.0)
    gate.report("slow", 1.9, wall=0.0)
    assert gate.holder(2.0, wall=0.0)[0].name == "slow"
    gate.report("slow", 1.5, wall=0.1)                    # an old stamp arriving late
    assert gate.participants["slow"].progress == 1.9
    gate.report("slow", 1.95, wall=0.2)
    assert gate.holder(2.0, wall=0.2)[0] is None


def test_a_participant_silent_for_the_timeout_is_lost_then_comes_back():
    gate = LockstepGate(timeout=5.0)
    gate.add("climber", 0.09)
    gate.report("climber", 3.0, wall=100.0)
    assert gate.holder(3.2, wall=104.9)[0] is not None    # still waited for
    holder, lost = gate.holder(3.2, wall=105.1)
    assert holder is None and [p.name for p in lost] == ["climber"]
    assert gate.holder(9.0, wall=106.0) == (None, [])     # no longer waited for
    assert gate.report("climber", 9.0, wall=107.0) is True  # back
    assert gate.holder(9.2, wall=107.0)[0].name == "climber"
    assert gate.participants["climber"].losses == 1


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        LockstepGate(timeout=0.0)
    with pytest.raises(ValueError):
        LockstepGate().add("x", -0.1)


def test_repeating_an_old_report_does_not_bring_a_lost_participant_back():
    gate = LockstepGate(timeout=1.0)
    gate.add("servo", 0.04)
    gate.report("servo", 1.0, wall=0.0)
    assert [p.name for p in gate.holder(2.0, wall=1.5)[1]] == ["servo"]
    assert gate.report("servo", 1.0, wall=1.6) is False   # the simulator polls the same stamp again
    assert gate.holder(2.0, wall=1.7) == (None, [])
    assert gate.participants["servo"].lost
