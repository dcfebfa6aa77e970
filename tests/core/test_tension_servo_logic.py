"""The Fig. 3.5 servo logic: saturation, modes, rates, bumpless switches, watchdog."""

from __future__ import annotations

import math

import pytest

from b2p2_core import servo as S
from b2p2_core import tension
from b2p2_core.robot import load_robot

R = load_robot()
DT = 0.01


class Rig:
    """Servo + two motor models, stepped with the servo's period."""

    def __init__(self, theta=0.0, el=None, config=None, tau=0.02):
        self.servo = S.TensionServo(R, config or S.ServoConfig())
        el = float(tension.tensioned_elongation(R, theta)) if el is None else el
        self.th = S.MotorModel(theta, tau=tau, max_velocity=2.0, lower=R.front.lower, upper=R.front.upper)
        self.el = S.MotorModel(el, tau=tau, max_velocity=0.1, lower=R.elongation.lower, upper=R.elongation.upper)
        self.t = 0.0
        self.states: list[S.ServoState] = []

    def tick(self, cmd=None, feedback=True, twist=(0.0, 0.0), keepalive=True):
        if cmd is not None:
            self.servo.command(cmd, self.t)
        elif keepalive:
            self.servo.command(S.FrontPartInput(), self.t)
        if twist is not None:
            self.servo.velocity(*twist, self.t)
        if feedback:
            self.servo.feedback(self.th.position, self.el.position, self.t)
        st = self.servo.step(self.t)
        m = {x.name: x for x in st.motors}
        for motor, name in ((self.th, R.front.name), (self.el, R.elongation.name)):
            motor.command(m[name].mode, m[name].setpoint, m[name].velocity_limit)
            motor.advance(DT)
        self.t += DT
        self.states.append(st)
        return st

    def run(self, n, **kw):
        st = None
        for _ in range(n):
            st = self.tick(**kw)
        return st

    def run_all(self, n, **kw):
        return [self.tick(**kw) for _ in range(n)]


def test_tensioned_reaches_goal_on_the_curve():
    rig = Rig()
    rig.tick(S.FrontPartInput(mode=S.MODE_TENSIONED, theta=1.0))
    st = rig.run(400)
    assert st.theta_setpoint == pytest.approx(1.0, abs=1e-9)
    assert rig.th.position == pytest.approx(1.0, abs=1e-4)
    assert rig.el.position == pytest.approx(float(tension.tensioned_elongation(R, 1.0)), abs=1e-4)
    assert st.perimeter == pytest.approx(R.track_nominal_length, abs=2e-4)
    assert not st.holding and st.violations == 0


def test_theta_saturation_and_rate_limits():
    rig = Rig()
    st = rig.tick(S.FrontPartInput(mode=S.MODE_TENSIONED, theta=3.0))
    assert st.active_limits & S.LIMIT_THETA_UPPER and st.active_limits & S.LIMIT_THETA_RATE
    prev = (st.theta_setpoint, st.elongation_setpoint)
    for _ in range(600):
        st = rig.tick()
        assert abs(st.theta_setpoint - prev[0]) <= rig.servo.config.theta_rate_max * DT + 1e-12
        assert abs(st.elongation_setpoint - prev[1]) <= rig.servo.config.elongation_rate_max * DT + 1e-12
        prev = (st.theta_setpoint, st.elongation_setpoint)
    assert st.theta_setpoint == pytest.approx(min(R.front.upper, rig.servo.tensioned_theta_bound()))
    st = rig.tick(S.FrontPartInput(theta=-9.0))
    assert st.active_limits & S.LIMIT_THETA_LOWER


def test_tensioned_is_synchronised_with_the_lead_screw():
    rig = Rig()
    rig.tick(S.FrontPartInput(mode=S.MODE_TENSIONED, theta=1.4))
    for _ in range(300):
        st = rig.tick()
        assert abs(st.elongation_setpoint - float(tension.tensioned_elongation(R, st.theta_setpoint))) <= 1e-4 + 1e-12
    assert any(s.active_limits & S.LIMIT_ELONGATION_RATE for s in rig.states)  # θ slowed for l


def test_relaxed_clamps_elongation_into_the_band():
    rig = Rig()
    st = rig.tick(S.FrontPartInput(mode=S.MODE_RELAXED, theta=0.8, elongation=0.0))
    st = rig.run(400)
    inset = (1.0 + S.TARGET_INSET) * rig.servo.config.perimeter_margin
    lo_p = R.track_min_length + inset
    band_lo = float(tension.elongation_for_length(R, 0.8, lo_p))
    assert st.elongation_setpoint == pytest.approx(band_lo, abs=1e-9)
    assert st.active_limits & S.LIMIT_TRACK_MIN
    assert st.perimeter >= R.track_min_length
    rig.tick(S.FrontPartInput(mode=S.MODE_KEEP, elongation=0.2))
    st = rig.run(400)
    hi_p = R.track_max_length - inset
    assert st.elongation_setpoint == pytest.approx(float(tension.elongation_for_length(R, 0.8, hi_p)), abs=1e-9)
    assert st.active_limits & S.LIMIT_TRACK_MAX
    # in between: free, no limit
    mid = 0.5 * (band_lo + float(tension.elongation_for_length(R, 0.8, hi_p)))
    rig.tick(S.FrontPartInput(elongation=mid))
    st = rig.run(300)
    assert st.elongation_setpoint == pytest.approx(mid) and st.active_limits == 0
    assert st.slack > 0.0


def test_relaxed_band_follows_theta():
    """l at the top of the band, θ goes to 0: l must come down with it, the perimeter never above L_max."""
    rig = Rig(theta=1.2)
    rig.tick(S.FrontPartInput(mode=S.MODE_RELAXED, elongation=0.2))
    rig.run(300)
    rig.tick(S.FrontPartInput(theta=0.0))
    st = rig.run(500)
    assert st.theta_setpoint == pytest.approx(0.0, abs=1e-9)
    assert max(s.perimeter for s in rig.states) <= R.track_max_length
    assert st.violations == 0


def test_mode_switches_are_bumpless():
    rig = Rig(theta=0.5)
    rig.tick(S.FrontPartInput(mode=S.MODE_RELAXED, theta=0.5, elongation=0.07))
    rig.run(200)
    before = rig.states[-1]
    st = rig.tick(S.FrontPartInput(mode=S.MODE_TENSIONED))
    assert abs(st.elongation_setpoint - before.elongation_setpoint) <= 0.05 * DT + 1e-12
    assert st.theta_setpoint == pytest.approx(before.theta_setpoint)
    assert st.retensioning
    st = rig.run(200)
    assert not st.retensioning
    assert st.elongation_setpoint == pytest.approx(float(tension.tensioned_elongation(R, 0.5)), abs=1e-4)
    before = st
    st = rig.tick(S.FrontPartInput(mode=S.MODE_RELAXED))  # no C_l given: stay where we are
    assert st.elongation_setpoint == pytest.approx(before.elongation_setpoint)
    assert st.elongation_command == pytest.approx(before.elongation_setpoint)


def test_rate_commands_integrate_without_windup():
    rig = Rig()
    rig.tick(S.FrontPartInput(mode=S.MODE_TENSIONED, command_type=S.COMMAND_RATE, theta_rate=0.3))
    st = rig.run(100, cmd=S.FrontPartInput(command_type=S.COMMAND_RATE, theta_rate=0.3))
    assert st.theta_setpoint == pytest.approx(0.303, abs=0.02)
    st = rig.tick(S.FrontPartInput(command_type=S.COMMAND_RATE, theta_rate=0.0))
    held = st.theta_setpoint
    st = rig.run(50, cmd=S.FrontPartInput(command_type=S.COMMAND_RATE, theta_rate=0.0))
    assert st.theta_setpoint == pytest.approx(held)
    st = rig.run(5, cmd=S.FrontPartInput(command_type=S.COMMAND_RATE, theta_rate=1e9))
    assert st.theta_setpoint - held <= 5 * DT * 1.0 + 1e-9


def test_bad_inputs_are_counted_and_ignored():
    rig = Rig()
    sv = rig.servo
    assert not sv.command(S.FrontPartInput(theta=math.inf), 0.0)
    assert not sv.command(S.FrontPartInput(mode=7), 0.0)
    assert not sv.command(S.FrontPartInput(command_type=S.COMMAND_RATE, theta_rate=math.nan), 0.0)
    assert not sv.feedback(math.nan, 0.1, 0.0)
    assert not sv.velocity(math.inf, 0.0, 0.0)
    assert (sv.counters["rejected_commands"], sv.counters["rejected_feedback"], sv.counters["rejected_twists"]) == (3, 1, 1)
    assert sv.command(S.FrontPartInput(theta=math.nan, elongation=math.nan), 0.0)  # NaN = keep


def test_watchdog_stale_feedback_holds_and_recovers():
    rig = Rig()
    rig.tick(S.FrontPartInput(mode=S.MODE_TENSIONED, theta=0.6))
    rig.run(20)
    st = rig.run(30, feedback=False)
    assert st.holding and "joint feedback stale" in st.hold_reason
    assert all(m.mode == S.MOTOR_HOLD for m in st.motors)
    held = rig.th.position
    rig.run(5, feedback=False)
    assert rig.th.position == held
    st = rig.tick()
    assert not st.holding and st.hold_reason == ""
    assert st.theta_setpoint == pytest.approx(held, abs=0.011)  # restarts from the measurement
    st = rig.run(200)
    assert st.theta_setpoint == pytest.approx(0.6)


def test_watchdog_silent_commands_hold_front_only():
    rig = Rig()
    rig.tick(S.FrontPartInput(mode=S.MODE_TENSIONED, theta=0.6))
    st = rig.run(80, keepalive=False, twist=(0.3, 0.0))
    assert st.holding and "front-part commands silent" in st.hold_reason
    modes = {m.name: m.mode for m in st.motors}
    assert modes[R.front.name] == S.MOTOR_HOLD and modes[R.left_track_joint] == S.MOTOR_VELOCITY
    assert st.tracks.left == pytest.approx(0.3) and st.tracks.right == pytest.approx(0.3)
    st = rig.tick(S.FrontPartInput(theta=0.6))
    assert not st.holding
    st = rig.run(80, twist=None)
    assert "cmd_vel silent" in st.hold_reason
    assert {m.name: m.mode for m in st.motors}[R.left_track_joint] == S.MOTOR_HOLD


def test_no_data_yet_holds():
    sv = S.TensionServo(R)
    st = sv.step(0.0)
    assert st.holding and "no joint feedback yet" in st.hold_reason
    assert all(m.mode == S.MOTOR_HOLD for m in st.motors)


def test_emergency_stop_disables_all_four():
    rig = Rig()
    rig.tick(S.FrontPartInput(mode=S.MODE_TENSIONED, theta=0.3), twist=(1.0, 0.0))
    rig.servo.emergency_stop(True)
    st = rig.tick(twist=(1.0, 0.0))
    assert st.holding and st.hold_reason.startswith("emergency stop")
    assert [m.mode for m in st.motors] == [S.MOTOR_DISABLED] * 4
    rig.servo.emergency_stop(False)
    st = rig.tick(twist=(1.0, 0.0))
    assert not st.holding


def test_cmd_vel_to_tracks_with_accel_limit_and_saturation():
    rig = Rig()
    rig.tick(S.FrontPartInput())
    st = rig.run(200, twist=(10.0, 2.0))
    assert max(abs(st.tracks.left), abs(st.tracks.right)) == pytest.approx(R.max_track_speed)
    assert (st.tracks.right - st.tracks.left) / (st.tracks.right + st.tracks.left) == pytest.approx(
        2.0 * R.track_gauge / 2 / 10.0)
    deltas = [abs(b.tracks.left - a.tracks.left) for a, b in zip(rig.states, rig.states[1:])]
    assert max(deltas) <= 3.0 * DT + 1e-12


def test_recovery_from_an_infeasible_start():
    """Start with a slack track below L_min (e.g. powered up after a derailment): l comes back."""
    lo = float(tension.elongation_for_length(R, 0.5, R.track_min_length))
    rig = Rig(theta=0.5, el=max(0.0, lo - 0.02))
    rig.tick(S.FrontPartInput(mode=S.MODE_RELAXED))
    st = rig.run(200)
    assert st.perimeter >= R.track_min_length
    assert rig.servo.counters["recoveries"] > 0


def test_config_validation():
    with pytest.raises(ValueError):
        S.TensionServo(R, S.ServoConfig(rate_hz=0.0))
    with pytest.raises(ValueError):
        S.TensionServo(R, S.ServoConfig(perimeter_margin=0.01))  # above L_max - K = 5 mm


def test_no_livelock_with_a_steady_state_error_at_the_band_edge():
    """A position loop that holds l a hair above its set-point (seen with the simulator):
    with l on the top edge of the band the servo must still bring θ down and then l down,
    not stall in recovery."""
    rig = Rig(theta=0.6, tau=0.0)

    def run(n):
        st = None
        for _ in range(n):
            st = rig.tick()
            if rig.el.mode == S.MOTOR_POSITION and abs(rig.el.position - rig.el.setpoint) < 1e-4:
                rig.el.position = rig.el.setpoint + 3e-7  # settles 0.3 µm outwards
        return st

    rig.tick(S.FrontPartInput(mode=S.MODE_RELAXED, theta=0.6, elongation=0.2))
    run(300)
    rig.tick(S.FrontPartInput(theta=0.1, elongation=0.2))  # along the top edge of the band
    st = run(600)
    assert st.theta_setpoint == pytest.approx(0.1, abs=1e-6)
    rig.tick(S.FrontPartInput(theta=0.1, elongation=0.0))
    st = run(300)
    assert st.active_limits & S.LIMIT_TRACK_MIN
    assert rig.el.position == pytest.approx(float(tension.elongation_for_length(
        R, 0.1, R.track_min_length + (1.0 + S.TARGET_INSET) * rig.servo.config.perimeter_margin)), abs=1e-5)
    assert st.violations == 0


def test_a_drop_out_keeps_every_set_point_since_the_last_sample_feasible():
    """Without feedback the motors may still be anywhere between the last sample and every set-point
    issued since: the box of all of them must stay in the band, however long the servo runs on."""
    lo_p, hi_p = S.TensionServo(R).perimeter_limits()
    top = float(tension.elongation_for_length(R, 1.0, hi_p))
    cfg = S.ServoConfig(initial_mode=S.MODE_RELAXED, joint_timeout=0.2)
    rig = Rig(theta=1.0, el=top - 0.003, config=cfg, tau=0.08)
    rig.run(5, cmd=S.FrontPartInput(mode=S.MODE_RELAXED))
    sample = (rig.servo.meas_theta, rig.servo.meas_l)
    states = rig.run_all(4, cmd=S.FrontPartInput(elongation=0.2), feedback=False)
    states += rig.run_all(14, cmd=S.FrontPartInput(theta=0.0, elongation=0.2), feedback=False)
    assert not any(s.holding for s in states)  # still inside joint_timeout
    ths = [sample[0]] + [s.theta_setpoint for s in states]
    els = [sample[1]] + [s.elongation_setpoint for s in states]
    assert max(els) > sample[1] + 0.001  # l did go up during the drop-out: the check is not vacuous
    pmin, pmax = tension.perimeter_box_bounds(R, min(ths), max(ths), min(els), max(els))
    assert lo_p - 1e-12 <= pmin and pmax <= hi_p + 1e-12
    st = rig.run(200, cmd=S.FrontPartInput(theta=0.0, elongation=0.2))  # feedback back: it gets there
    assert st.theta_setpoint == pytest.approx(0.0, abs=1e-9) and st.violations == 0


def test_a_late_tick_moves_the_set_points_by_one_step_only():
    rig = Rig()
    rig.tick(S.FrontPartInput(mode=S.MODE_TENSIONED, theta=1.0))
    before = rig.run(3)
    for motor in (rig.th, rig.el):  # 30 periods without a tick: the motors reach the set-points in force
        motor.advance(0.3)
    rig.t += 0.3
    st = rig.tick()
    assert not st.holding
    assert abs(st.theta_setpoint - before.theta_setpoint) <= rig.servo.config.theta_rate_max * DT + 1e-12
    assert abs(st.elongation_setpoint - before.elongation_setpoint) <= rig.servo.config.elongation_rate_max * DT + 1e-12


def test_stamped_feedback_counts_from_when_it_was_taken():
    sv = S.TensionServo(R)
    el = float(tension.tensioned_elongation(R, 0.0))
    sv.command(S.FrontPartInput(), 1.0)
    sv.velocity(0.0, 0.0, 1.0)
    assert sv.feedback(0.0, el, 1.0, measured_at=0.75)  # received now, taken 0.25 s ago
    st = sv.step(1.0)
    assert st.holding and "joint feedback stale (0.25 s > 0.20 s)" in st.hold_reason
    assert sv.feedback(0.0, el, 1.01, measured_at=1.0)
    assert not sv.step(1.01).holding
    assert not sv.feedback(0.1, el, 1.02, measured_at=0.99)  # older than the sample held: ignored
    assert sv.counters["out_of_order_feedback"] == 1 and sv.meas_theta == 0.0
    assert sv.feedback(0.0, el, 1.03, measured_at=5.0)  # a stamp ahead of the clock counts as now
    assert sv.t_feedback == 1.03
